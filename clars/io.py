"""Atomic file writes (an interrupted job never leaves a half-written file that looks complete), and
a run's metrics file, which every reader of runs opens through `metrics_lines`."""

from __future__ import annotations

import contextlib
import gzip
import json
import os
import tempfile
import zlib
from pathlib import Path

from clars.errors import ClarsError

_UMASK = os.umask(0)
os.umask(_UMASK)

# One JSON line per episode. Written as plain text while the run goes (appendable, resumable) and
# compressed when it finishes: the text of a 500000-step run is ~10 MB, eight times its gzip.
METRICS = "metrics.jsonl.gz"
METRICS_PARTIAL = "metrics.jsonl.partial"
METRICS_TEXT = "metrics.jsonl"  # a run finished before metrics were compressed (the study's older runs)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600 files; give them the usual permissions
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write(path: str | os.PathLike, data: str | bytes) -> None:
    """Write ``data`` (text or bytes) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        if isinstance(data, str):
            tmp.write_text(data, encoding="utf-8")
        else:
            tmp.write_bytes(data)


def write_json(path: str | os.PathLike, obj) -> None:
    """Write ``obj`` as indented, key-sorted JSON (stable bytes for the same content)."""
    atomic_write(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def gzip_bytes(text: str) -> bytes:
    """``text`` gzip-compressed with no time stamp or file name in the header, so the same text gives
    the same bytes on every run."""
    return gzip.compress(text.encode("utf-8"), compresslevel=9, mtime=0)


def metrics_path(run_dir: str | os.PathLike) -> Path:
    """A finished run's metrics file: ``metrics.jsonl.gz``, or the plain ``metrics.jsonl`` of a run
    finished before compression (the name of the compressed one, if neither exists)."""
    run_dir = Path(run_dir)
    text = run_dir / METRICS_TEXT
    return text if text.exists() and not (run_dir / METRICS).exists() else run_dir / METRICS


def metrics_lines(run_dir: str | os.PathLike) -> list[str]:
    """The lines of a finished run's metrics file (`metrics_path`), decompressed."""
    path = metrics_path(run_dir)
    data = path.read_bytes()
    try:
        return (gzip.decompress(data) if path.suffix == ".gz" else data).decode("utf-8").splitlines()
    except (OSError, EOFError, zlib.error, UnicodeDecodeError) as err:  # a truncated or foreign file
        raise ClarsError(f"{path}: not a readable metrics file ({type(err).__name__})") from None


def write_metrics(run_dir: str | os.PathLike, records) -> None:
    """A metrics file of ``records`` (dicts) as a finished run has it: for tests and tools that make runs."""
    atomic_write(Path(run_dir) / METRICS, gzip_bytes("".join(json.dumps(r, sort_keys=True) + "\n" for r in records)))
