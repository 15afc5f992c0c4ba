"""App: the Hydra app and one job, the benchmark, the pre-flight folder check and the sweep glue; nothing imports it."""

__all__ = ["bench", "job", "main", "preflight", "sweep_check", "sweep_compose", "sweep_resume"]
