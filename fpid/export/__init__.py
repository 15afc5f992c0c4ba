"""Export: a run's tuned controller as self-contained C99, checked bit for bit against the reference kernel."""

from fpid.lazy import attributes

__all__ = ["Export", "RunSource", "export_controller", "export_run", "load_run"]
__getattr__ = attributes(__name__, {"Export": "fpid.export.writer", "export_controller": "fpid.export.writer",
                                    "RunSource": "fpid.export.run_folder", "load_run": "fpid.export.run_folder"})


def export_run(directory, controller: str = "pso_fuzzy_pid", out=None, precision: str = "double",
               prefix: str | None = None, check_trace: bool = True):
    """Export row `controller` of a finished run into out (default RUN/export/PREFIX-PRECISION); an Export back."""
    from fpid.export.run_folder import load_run, recorded_u
    from fpid.export.writer import check_prefix, export_controller

    prefix = check_prefix(prefix or controller)
    source = load_run(directory, controller)
    out = source.directory / "export" / f"{prefix}-{precision}" if out is None else out
    recorded = None
    if check_trace and "sensor noise" not in source.provenance:
        recorded = recorded_u(source.directory, controller)
    return export_controller(source.problem, source.theta, out, precision, prefix, source.provenance, recorded)

