"""The settings that shape a tuning result as plain JSON values, and their digest (resume refuses a mismatch)."""

import hashlib
import json
from dataclasses import asdict

import numpy as np

from fpid.names import PARAMETER_NAMES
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


OPTION_KEYS = {"inertia_start": "inertia.start", "inertia_end": "inertia.end"}  # options not named as typed
SIM_KEYS = {"disturbance_amplitude": "disturbance.amplitude", "disturbance_frequency": "disturbance.frequency",
            "noise_std": "disturbance.noise_std"}


def typed(record: dict) -> dict:
    """A settings record keyed as a user types: optimizer.c1, controller.kp0, bounds.kp0, sim.disturbance.amplitude."""
    flat = {}

    def put(prefix, tree):
        for key, value in tree.items():
            if isinstance(value, dict):
                put(f"{prefix}{key}.", value)
            else:
                flat[f"{prefix}{key}"] = value

    record = json.loads(json.dumps(record))  # a copy
    controller, optimizer, sim = record.get("controller", {}), record.get("optimizer", {}), record.get("sim", {})
    flat.update({f"controller.{name}": value for name, value in zip(PARAMETER_NAMES, controller.pop("baseline", []))})
    flat.update({f"controller.output_scales.{name}": value
                 for name, value in zip(("kp", "ki", "kd"), controller.pop("output_scales", []))})
    flat.update({f"bounds.{name}": value for name, value in zip(PARAMETER_NAMES, record.pop("bounds", []))})
    flat.update({f"optimizer.{OPTION_KEYS.get(name, name)}": value
                 for name, value in (optimizer.pop("options", None) or {}).items()})
    flat.update({f"sim.{SIM_KEYS[name]}": sim.pop(name) for name in list(sim) if name in SIM_KEYS})
    put("", record)
    return flat


def differences(saved: dict | None, current: dict | None, shown: int = 3) -> str:
    """': key (a there, b now), ...' for the settings that differ, named as typed, or '' when unknown."""
    if not saved or not current:
        return ""
    old, new = typed(saved), typed(current)
    keys = sorted(key for key in old.keys() | new.keys() if old.get(key) != new.get(key))
    listed = ", ".join(f"{key} ({old.get(key)!r} there, {new.get(key)!r} now)" for key in keys[:shown])
    return f": {listed}" + (f" and {len(keys) - shown} more" if len(keys) > shown else "") if keys else ""


def check_same_settings(note: dict, settings: Settings, where) -> None:
    """ValueError naming (as typed) the settings that differ when a checkpoint note was written with others."""
    if note.get("digest") != settings_digest(settings):
        raise ValueError(f"resume: {where} was written with other settings"
                         f"{differences(note.get('settings'), settings_record(settings))}; repeat the interrupted "
                         "run's overrides exactly")
