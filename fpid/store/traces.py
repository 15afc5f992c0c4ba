"""traces.mcap: one /<controller>/state topic per controller, a JSON message per step with a jsonschema."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
from mcap.reader import make_reader
from mcap.writer import Writer

from fpid.names import TRACE_FIELDS
from fpid.store.files import RunFileError, atomic_path

STATE_SCHEMA = {
    "title": "fpid.ControllerState",
    "description": "One control step: t (s), r, z, e (m), ec (m/s), u (rudder units), kp, ki, kd.",
    "type": "object",
    "properties": {name: {"type": "number"} for name in TRACE_FIELDS},
    "required": list(TRACE_FIELDS),
}

MESSAGE = "{" + ", ".join(f'"{name}": %r' for name in TRACE_FIELDS) + "}"  # one JSON message per step


def write_traces(traces: dict[str, pd.DataFrame], path: Path) -> None:
    """Write one /<controller>/state topic per trace, a JSON message per step, log_time in sim ns."""
    with atomic_path(path) as temporary, open(temporary, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="fpid")
        schema = writer.register_schema(name=STATE_SCHEMA["title"], encoding="jsonschema",
                                        data=json.dumps(STATE_SCHEMA).encode())
        for controller, frame in traces.items():
            channel = writer.register_channel(topic=f"/{controller}/state", message_encoding="json",
                                              schema_id=schema)
            values = frame[list(TRACE_FIELDS)].to_numpy(dtype=float)
            if not np.all(np.isfinite(values)):
                raise ValueError(f"{path}: the {controller} trace holds NaN or inf, which JSON cannot carry")
            for sequence, row in enumerate(values.tolist()):
                log_time = int(round(row[0] * 1e9))
                data = (MESSAGE % tuple(row)).encode()  # the bytes json.dumps gives, a third faster
                writer.add_message(channel, log_time=log_time, data=data, publish_time=log_time, sequence=sequence)
        writer.finish()


def read_traces(path: Path) -> dict[str, pd.DataFrame]:
    """Traces back from MCAP: {controller: DataFrame of TRACE_FIELDS}; RunFileError when damaged."""
    path = Path(path)
    if not path.is_file():
        raise RunFileError(f"{path}: missing")
    rows: dict[str, list] = {}
    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream)
            for _, channel, message in reader.iter_messages(log_time_order=False):
                controller = channel.topic.strip("/").split("/")[0]
                rows.setdefault(controller, []).append(json.loads(message.data))
    except Exception as error:
        raise RunFileError(f"{path}: unreadable MCAP ({error.__class__.__name__}: {error})") from None
    return {name: pd.DataFrame(values, columns=list(TRACE_FIELDS)) for name, values in rows.items()}
