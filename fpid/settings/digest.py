"""The settings that shape a tuning result as plain JSON values, and their digest (resume refuses a mismatch)."""

import hashlib
import json
from dataclasses import asdict

import numpy as np

from fpid.settings.settings import Settings


def settings_record(settings: Settings) -> dict:
    """Everything that shapes the tuning result (not workers), as plain JSON values."""
    parts = asdict(settings)
    parts.pop("workers")
    if parts["given"] is None:  # no given controller: the record (and a checkpoint's digest) as before it existed
        parts.pop("given")
    return json.loads(json.dumps(parts, sort_keys=True, default=lambda value: np.asarray(value).tolist()))


def settings_digest(settings: Settings) -> str:
    """SHA-256 of settings_record (hex)."""
    return hashlib.sha256(json.dumps(settings_record(settings), sort_keys=True).encode()).hexdigest()
