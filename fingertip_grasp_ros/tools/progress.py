"""A one-line progress bar on stderr (only when stderr is a terminal, or when forced)."""
from __future__ import annotations

import sys
import time


class ProgressBar:
    """``bar(done, total)`` redraws ``label [#####.....] done/total  rate  ETA``.

    The rate and the time left count only what was done since the first call (a resumed run
    starts with work already done).

    Parameters
    ----------
    label : str
    stream : file, optional
        Default sys.stderr.
    enabled : bool, optional
        Default: whether the stream is a terminal (so logs and CI output stay clean).
    """

    def __init__(self, label: str, stream=None, enabled: bool | None = None, width: int = 30):
        self.label, self.width = label, width
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.started = time.monotonic()
        self.finished = False
        self.first_done = None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or self.finished:
            return
        total = max(int(total), 1)
        filled = int(self.width * min(done, total) / total)
        if self.first_done is None:
            self.first_done = done
        elapsed = time.monotonic() - self.started
        speed = (done - self.first_done) / elapsed if elapsed > 0 else 0.0
        rate = f'{speed:.2f}/s' if elapsed > 0 else ''
        if speed > 0 and done < total:
            rate += f' ETA {format_seconds((total - done) / speed)}'
        self.stream.write(f'\r{self.label} [{"#" * filled}{"." * (self.width - filled)}] '
                          f'{done}/{total} {rate}')
        if done >= total:
            self.stream.write('\n')
            self.finished = True
        self.stream.flush()


def format_seconds(seconds: float) -> str:
    """``1:02:03``, ``2:03`` or ``5 s``."""
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, seconds = divmod(rest, 60)
    if hours:
        return f'{hours}:{minutes:02d}:{seconds:02d}'
    return f'{minutes}:{seconds:02d}' if minutes else f'{seconds} s'
