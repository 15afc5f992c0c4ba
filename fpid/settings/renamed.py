"""Keys that moved: an old override fails with one line naming the new key; the parser of override text."""

RENAMED = (  # old key (or prefix) -> where it lives now; an old override fails with this line
    ("pso.bounds.", "bounds."),
    ("pso.iterations", "optimizer.budget (closed-loop evaluations: swarm_size x (iterations + 1))"),
    ("pso.selection", "optimizer.constraints"),
    ("pso.", "optimizer."),
    ("pso", "optimizer (optimizer=pso)"),
)


def split_override(text) -> tuple[str, str]:
    """(key, value) of a command-line override, its + / ~ prefix dropped; value '' when it has none."""
    key, _, value = str(text).lstrip("+~").partition("=")
    return key, value


def renamed_key(overrides) -> str | None:
    """A line naming the new key of the first override that uses an old one, or None."""
    for text in overrides:
        key, _ = split_override(text)
        for old, new in RENAMED:
            if old.endswith(".") and key.startswith(old):
                moved = new + key[len(old):] if new.endswith(".") else new
                return f"{key}: moved to {moved}" + (" (with optimizer=pso)" if old == "pso." else "")
            if key == old:
                return f"{key}: moved to {new}"
    return None

