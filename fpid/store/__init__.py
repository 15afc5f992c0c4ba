"""Store: run files written atomically (Parquet, MCAP, checkpoints, run.json, run.log, figures) and read back."""

from fpid.lazy import attributes

__all__ = ["CHECKPOINT", "CHECKPOINT_TABLE", "Run", "RunFileError", "RunWriteError", "atomic_path", "checkpoint_size",
           "read_checkpoint", "read_run", "read_table", "read_traces", "say", "write_checkpoint", "write_table",
           "write_traces"]
__getattr__ = attributes(__name__, {
    "CHECKPOINT": "fpid.store.files", "RunFileError": "fpid.store.files", "RunWriteError": "fpid.store.files",
    "atomic_path": "fpid.store.files", "say": "fpid.store.files",
    "Run": "fpid.store.tables", "read_run": "fpid.store.tables", "read_table": "fpid.store.tables",
    "write_table": "fpid.store.tables", "read_traces": "fpid.store.traces", "write_traces": "fpid.store.traces",
    "CHECKPOINT_TABLE": "fpid.store.checkpoint", "checkpoint_size": "fpid.store.checkpoint",
    "read_checkpoint": "fpid.store.checkpoint", "write_checkpoint": "fpid.store.checkpoint",
})
