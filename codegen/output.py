"""Writing a folder of generated files: all or nothing, one writer at a time.

:func:`write` replaces the files of ``out_dir`` as one step:

1. it takes an exclusive lock on ``<folder>/.generate.lock`` (``fcntl.flock``), so that two
   generates into one folder serialise instead of mixing their files;
2. it writes every file into a fresh staging folder beside ``out_dir`` (the same file system,
   so that the renames below are atomic);
3. it moves each file it replaces, and each file the previous manifest listed that this one
   does not, into a backup folder beside ``out_dir``;
4. it moves the staged files in, and deletes the staging and backup folders.

A failure anywhere in 2-4 puts back every file it moved out, removes every file it moved in,
deletes both folders, and raises ValueError naming the folder and the cause: the folder holds
exactly what it held before. An interrupt (Ctrl-C) in 2-4 is undone the same way and goes on.
The lock file stays, empty (git ignores it; so does ``codegen check``).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

MANIFEST = "manifest.json"  # codegen.manifest.NAME: the previous write's list of files
LOCK = ".generate.lock"


@contextlib.contextmanager
def locked(out_dir: Path):
    """Hold the folder's write lock, blocking until another writer releases it (and saying
    so on stderr, so that a wait does not look like a hang)."""
    with open(out_dir / LOCK, "a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(
                f"waiting for another generate into {out_dir} to finish (it holds"
                f" {out_dir / LOCK})",
                file=sys.stderr,
                flush=True,
            )
            fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _previous(out_dir: Path) -> set[str]:
    """The files the folder's manifest lists (a previous write's), or none."""
    try:
        listed = json.loads((out_dir / MANIFEST).read_text(encoding="utf-8"))["files"]
        return {n for n in listed if isinstance(n, str) and n == Path(n).name}
    except (OSError, ValueError, KeyError, TypeError):
        return set()


def write(files: dict[str, str], out_dir: Path) -> tuple[list[Path], list[Path]]:
    """Replace ``out_dir``'s files by ``files`` ({name: text}) all or nothing (see the module);
    also remove what the previous manifest listed and ``files`` does not. Returns the paths
    written and the paths removed."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"output folder {str(out_dir)!r}: is a file, not a folder")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"output folder {str(out_dir)!r}: cannot create it ({e.strerror})") from e
    if not os.access(out_dir, os.W_OK):
        raise ValueError(f"output folder {str(out_dir)!r}: not writable")
    with locked(out_dir):
        for name in files:
            path = out_dir / name
            if path.is_symlink() or (path.exists() and not path.is_file()):
                raise ValueError(
                    f"output folder {str(out_dir)!r}: {name} is not a regular file (a folder or"
                    " a link); the generator writes a file there and will not replace it"
                )
        stale = sorted(_previous(out_dir) - set(files))
        staging = backup = None
        placed: list[str] = []  # moved into out_dir
        backed: list[str] = []  # moved out of it, into backup
        try:
            staging = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.new-"))
            backup = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.old-"))
            for name, text in files.items():
                fd = os.open(staging / name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
                with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
                    fh.write(text)
            for name in [*files, *stale]:
                if (out_dir / name).exists() or (out_dir / name).is_symlink():
                    os.replace(out_dir / name, backup / name)
                    backed.append(name)
            for name in files:
                os.replace(staging / name, out_dir / name)
                placed.append(name)
        except OSError as e:
            _undo(out_dir, backup, placed, backed)
            raise ValueError(f"output folder {str(out_dir)!r}: write failed ({e})") from e
        except BaseException:  # Ctrl-C or a kill signal turned exception, mid-way: undo too
            _undo(out_dir, backup, placed, backed)
            raise
        finally:
            for folder in (staging, backup):
                if folder is not None:
                    shutil.rmtree(folder, ignore_errors=True)
    return [out_dir / n for n in files], [out_dir / n for n in stale]


def _undo(out_dir: Path, backup: Path | None, placed: list[str], backed: list[str]) -> None:
    """Put the folder back as it was: the files moved in out, the files moved out back in."""
    for name in placed:
        if name not in backed:
            with contextlib.suppress(OSError):
                (out_dir / name).unlink()
    for name in backed:
        with contextlib.suppress(OSError):
            os.replace(backup / name, out_dir / name)
