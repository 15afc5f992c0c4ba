"""Which keys fpid knows: the ones parsing reads, recorded as it reads them; any other key is refused in one line."""

import difflib
from collections.abc import Mapping
from functools import cache

import yaml

from fpid.settings.location import CONFIG_DIR

APP_KEYS = ("experiment_name", "resume", "overwrite", "debug", "progress", "figures", "traces")  # read by the app


class Recorder(Mapping):
    """A read-only view of a nested mapping that notes every key read (and every mapping iterated) by dotted path."""

    def __init__(self, tree: Mapping, path: str = "", read: set | None = None, walked: set | None = None):
        self.tree, self.path = tree, path
        self.read = set() if read is None else read  # keys read one by one
        self.walked = set() if walked is None else walked  # mappings iterated whole: all their keys read

    def _key(self, key) -> str:
        return f"{self.path}.{key}" if self.path else str(key)

    def __getitem__(self, key):
        value = self.tree[key]
        if isinstance(value, Mapping):
            return Recorder(value, self._key(key), self.read, self.walked)
        self.read.add(self._key(key))
        return value

    def __iter__(self):
        self.walked.add(self.path)
        return iter(self.tree)

    def __len__(self) -> int:
        return len(self.tree)

    def __contains__(self, key) -> bool:
        return key in self.tree

    def unread(self) -> list[str]:
        """Leaf keys of the whole tree that were never read, nor under a mapping that was iterated."""
        found = []

        def visit(tree, path):
            if path in self.walked:
                return
            if not isinstance(tree, Mapping):
                if path not in self.read:
                    found.append(path)
                return
            for key, value in tree.items():
                visit(value, f"{path}.{key}" if path else str(key))

        visit(self.tree, self.path)
        return sorted(found)


def leaves(tree, prefix: str = "") -> list[str]:
    """Dotted paths of a YAML tree's leaves (its defaults list and hydra section left out)."""
    if not isinstance(tree, dict):
        return [prefix] if prefix else []
    return [leaf for name, item in tree.items() if name not in ("defaults", "hydra")
            for leaf in leaves(item, f"{prefix}.{name}" if prefix else str(name))]


@cache
def config_keys() -> dict[str, tuple[str, ...]]:
    """Every leaf key of the group files in conf/ (under its group's path) -> the choices that have it."""
    keys = {key: () for key in APP_KEYS}
    for path in sorted(CONFIG_DIR.rglob("*.yaml")):
        group = path.parent.relative_to(CONFIG_DIR).parts
        if group[:1] in (("hydra",), ("experiment",)):
            continue
        choice = f"{'/'.join(group)}={path.stem}" if group else ""
        try:
            tree = yaml.safe_load(path.read_text()) or {}
        except yaml.YAMLError:
            continue

        for key in leaves(tree, ".".join(group)):
            keys[key] = keys.get(key, ()) + ((choice,) if choice else ())
    return keys


def unknown_key_error(keys: list[str], known: list[str]) -> ValueError:
    """One line naming the first unknown key: the choice that has it, or the nearest key this config knows."""
    key, more = keys[0], f" (and {len(keys) - 1} more: {', '.join(keys[1:4])})" if len(keys) > 1 else ""
    owners = config_keys().get(key)
    if owners:
        return ValueError(f"{key}: not a key of this config ({' and '.join(owners)} has it); it would be "
                          f"ignored{more}")
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6) or difflib.get_close_matches(
        key, list(config_keys()), n=1, cutoff=0.6)
    hint = f" (did you mean `{close[0]}`?)" if close else ""
    return ValueError(f"{key}: not a key fpid knows{hint}; it would be ignored{more}")
