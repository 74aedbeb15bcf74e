"""The JSON-lines record files of ``evaluate`` and ``evaluate --clutter``: one record a line,
appended as each run ends, so a killed run loses only the record it was writing."""
from __future__ import annotations

import json
import os


def read_records(path: str) -> list[dict]:
    """The whole records of ``path`` (none when it does not exist); a line cut by an
    interruption is skipped, so its run is done again."""
    records = []
    if os.path.exists(path):
        with open(path) as lines:
            for line in lines:
                try:
                    records.append(json.loads(line))
                except json.JSONDecodeError:
                    continue
    return records


def drop_cut_line(path: str) -> None:
    """Cut ``path`` back to its last whole line: a run killed while writing its record leaves
    a line without its newline, and the next record appended to it would be lost with it."""
    if not os.path.exists(path):
        return
    with open(path, 'rb+') as lines:
        text = lines.read()
        if text and not text.endswith(b'\n'):
            lines.truncate(text.rfind(b'\n') + 1)
