"""CPU seconds spent by this process and every process under it (pool workers, a Ray cluster
it started), read from /proc: what a benchmark on a shared machine measures beside wall time.

Processes come and go during a run (a pool's workers, Ray's), so a thread samples the tree
every ``interval`` seconds and keeps each process's last reading; a process's CPU after its
last sample before it ends is missed (at most ``interval`` seconds of it).
"""
import os
import threading

_TICKS = os.sysconf('SC_CLK_TCK')


def _stat(pid: int):
    """``(parent pid, CPU seconds of the process itself)``, or None when it is gone."""
    try:
        with open(f'/proc/{pid}/stat') as stat:
            fields = stat.read().rsplit(')', 1)[1].split()
    except OSError:
        return None
    # after the name: state, ppid, ..., utime (14th field overall), stime (15th)
    return int(fields[1]), (int(fields[11]) + int(fields[12])) / _TICKS


def process_kind(pid: int) -> str:
    """What a process is, in a word: ``ray worker`` (Ray retitles its workers ``ray::…``), a
    program's name (``raylet``, ``gcs_server``), a Python script's (``agent.py``), or
    ``python -c`` (a spawned pool worker); ``gone`` when it has ended."""
    try:
        with open(f'/proc/{pid}/comm') as comm:
            name = comm.read().strip()
        with open(f'/proc/{pid}/cmdline', 'rb') as cmdline:
            words = [w.decode(errors='replace') for w in cmdline.read().split(b'\0') if w]
    except OSError:
        return 'gone'
    if name.startswith('ray::') or (words and words[0].startswith('ray::')):
        return 'ray worker'
    if not name.startswith('python'):
        return name
    script = next((w for w in words[1:] if not w.startswith('-')), '')
    return os.path.basename(script) if script.endswith('.py') else 'python -c'


def tree_cpu(root: int) -> dict:
    """``{pid: CPU seconds}`` of ``root`` and every live process under it."""
    stats = {}
    for name in os.listdir('/proc'):
        if name.isdigit():
            stat = _stat(int(name))
            if stat is not None:
                stats[int(name)] = stat
    children = {}
    for pid, (parent, _) in stats.items():
        children.setdefault(parent, []).append(pid)
    found, todo = {}, [root]
    while todo:
        pid = todo.pop()
        if pid in stats:
            found[pid] = stats[pid][1]
            todo.extend(children.get(pid, []))
    return found


class TreeCpuMeter:
    """CPU seconds of this process's tree between :meth:`start` and :meth:`stop`."""

    def __init__(self, interval: float = 0.5):
        self.interval = interval
        self._seen, self._base, self._kinds = {}, {}, {}
        self._stop = threading.Event()
        self._thread = None

    def _sample(self) -> None:
        for pid, seconds in tree_cpu(os.getpid()).items():
            self._seen[pid] = max(self._seen.get(pid, 0.0), seconds)
            kind = process_kind(pid)
            if kind == 'ray worker' or pid not in self._kinds:  # a worker is retitled late
                self._kinds[pid] = kind

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            self._sample()

    def start(self) -> 'TreeCpuMeter':
        self._base = tree_cpu(os.getpid())  # what the processes alive now had already spent
        self._seen = dict(self._base)
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> float:
        """CPU seconds spent since :meth:`start` (by processes alive then, or started since)."""
        self._stop.set()
        self._thread.join()
        self._sample()
        return sum(self.by_kind().values())

    def by_kind(self) -> dict:
        """CPU seconds since :meth:`start` by :func:`process_kind` (after :meth:`stop`)."""
        kinds = {}
        for pid, seconds in self._seen.items():
            kind = self._kinds.get(pid, 'gone')
            kinds[kind] = kinds.get(kind, 0.0) + seconds - self._base.get(pid, 0.0)
        return kinds
