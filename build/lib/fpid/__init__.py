"""fpid: constrained PSO tuning of a six-parameter fuzzy PID depth controller."""

__all__ = ["Problem", "TuneResult", "compose", "tune"]
_HOMES = {"Problem": "fpid.problem", "TuneResult": "fpid.tuning", "compose": "fpid.hydra_compose", "tune": "fpid.tuning"}


def __getattr__(name: str):
    """fpid.Problem, fpid.tune, ... imported on first use, so `python -m fpid.run -m` starts without numba or pandas."""
    if name not in _HOMES:
        raise AttributeError(f"module 'fpid' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(_HOMES[name]), name)
