"""Package attributes loaded on first use (PEP 562), so that importing a package costs nothing until it is used."""

import importlib


def attributes(package: str, homes: dict[str, str]):
    """A module __getattr__ for package: each public name from its home module, imported when first asked for."""

    def __getattr__(name: str):
        if name not in homes:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        home = homes[name]
        module = importlib.import_module(home)
        return module if home == f"{package}.{name}" else getattr(module, name)

    return __getattr__
