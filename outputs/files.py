"""Output files that never clobber what they should not (no PyBullet here).

- :func:`check_output_path` before any work starts: the target's folder
  exists or can be made and is writable, and the target is a regular file or
  absent; otherwise a ValueError naming the flag (or key) and the path.
- :func:`atomic_write_text` / :func:`atomic_write_bytes`: the data goes to
  a temporary file in the target's folder, is put on disk, and is renamed
  over the target, so a reader sees the old file or the new one, never half
  of one. They refuse a target that exists and is not a regular file: a
  device node such as ``/dev/full``, a folder or a pipe is never replaced.
- :func:`safe_name`: a name used inside a file name (a world's ``name``),
  restricted to ``[A-Za-z0-9._-]``.

Benchmarks and the simulator both import this module; it needs only the
standard library.
"""

from __future__ import annotations

import os
import re
import secrets
import stat
from pathlib import Path

__all__ = ["check_output_path", "atomic_write_text", "atomic_write_bytes", "safe_name", "NAME_MAX_LENGTH"]

#: Longest name :func:`safe_name` returns (file systems allow 255 bytes for a whole file name).
NAME_MAX_LENGTH = 100

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]")


def _as_path(path: object, what: str) -> Path:
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"{what}: a path is needed, got {path!r} ({type(path).__name__})")
    text = os.fspath(path)
    if not isinstance(text, str):
        text = os.fsdecode(text)
    if not text.strip():
        raise ValueError(f"{what}: the path is empty")
    if "\0" in text:
        raise ValueError(f"{what} {_short(text)!r}: a path cannot hold a NUL character")
    return Path(text)


def _short(p: object) -> str:
    text = str(p)
    return text if len(text) <= 80 else text[:40] + "..." + text[-30:]


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _check_target(target: Path, what: str) -> None:
    """The target is absent or (after symlinks) a regular file."""
    try:
        st = os.stat(target)
    except FileNotFoundError:
        if target.is_symlink():
            raise ValueError(f"{what} {_short(target)}: a link to nowhere ({os.readlink(target)}); "
                             "remove it or choose another path") from None
        return
    except NotADirectoryError:
        return  # a parent is a file: the folder check says so
    except OSError as err:
        raise ValueError(f"{what} {_short(target)}: cannot be checked ({err.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{what} {_short(target)} is {_kind(st.st_mode)}, not a regular file; "
                         "give the path of a file to write")


def _name_max(folder: Path) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


def check_output_path(path: str | os.PathLike, what: str = "--out") -> Path:
    """Check, before any work, that ``path`` can be written; return it as a Path.

    The target must be absent or a regular file (a symlink to one is
    fine); its folder must exist or be creatable (it is created, so that a
    long run cannot fail at its end for want of it) and writable, which is
    probed by creating and removing a temporary file there; an existing
    target must be writable too (results files are appended to in place).

    Parameters
    ----------
    path : str or path-like
    what : str
        The flag or key the path came from, for the message (``--out``,
        ``--log``, ``out in sweep.toml``).

    Raises
    ------
    ValueError
        Naming ``what``, the path and what is wrong with it.
    """
    p = _as_path(path, what)
    if p.name in ("", ".", ".."):
        raise ValueError(f"{what} {_short(p)}: give a file name, not a folder")
    _check_target(p, what)
    folder = p.parent
    # The nearest existing ancestor must be a folder; everything below it is made.
    missing: list[Path] = []
    probe = folder
    while True:
        try:
            st = os.stat(probe)
        except FileNotFoundError:
            missing.append(probe)
            if probe.parent == probe:
                raise ValueError(f"{what} {_short(p)}: no folder of it exists") from None
            probe = probe.parent
            continue
        except NotADirectoryError:
            missing.append(probe)
            probe = probe.parent
            continue
        except OSError as err:
            raise ValueError(f"{what} {_short(p)}: cannot check the folder {_short(probe)} ({err.strerror})") from None
        if not stat.S_ISDIR(st.st_mode):
            raise ValueError(f"{what} {_short(p)}: {_short(probe)} is {'a file' if stat.S_ISREG(st.st_mode) else _kind(st.st_mode)}, "
                             "not a folder")
        break
    if len(p.name.encode(errors="surrogateescape")) > _name_max(probe):
        raise ValueError(f"{what} {_short(p)}: the file name is longer than {_name_max(probe)} bytes")
    made: list[Path] = []
    try:
        for d in reversed(missing):
            os.mkdir(d)
            made.append(d)
        fd, tmp = _open_temp(folder, ".write-check")
        os.close(fd)
        os.unlink(tmp)
    except OSError as err:
        for d in reversed(made):
            try:
                os.rmdir(d)
            except OSError:
                pass
        raise ValueError(f"{what} {_short(p)}: cannot write in the folder {_short(folder)} ({err.strerror})") from None
    if p.exists() and not os.access(p, os.W_OK):
        raise ValueError(f"{what} {_short(p)}: the file is not writable")
    return p


def _open_temp(folder: Path, stem: str) -> tuple[int, str]:
    """A new file in ``folder`` (mode 0666 less the umask, like a plain open)."""
    for _ in range(100):
        name = os.path.join(folder, f".{stem[:60]}.{secrets.token_hex(6)}.tmp")
        try:
            return os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), name
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name in {folder}")


def atomic_write_bytes(path: str | os.PathLike, data: bytes, what: str = "output") -> Path:
    """Write ``data`` to ``path`` by a temporary file in its folder and a rename.

    The folder is created if missing. A symlink is followed (the file it
    points to is replaced, the link kept). An existing target keeps its
    permission bits.

    Raises
    ------
    ValueError
        If the target exists and is not a regular file (a device node, a
        folder, a pipe): such a target is never replaced. Also for a path
        that cannot be written, naming ``what`` and the path.
    """
    p = _as_path(path, what)
    if p.is_symlink():
        p = Path(os.path.realpath(p))
    _check_target(p, what)
    folder = p.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"{what} {_short(p)}: cannot make the folder {_short(folder)} ({err.strerror})") from None
    mode = None
    try:
        mode = stat.S_IMODE(os.stat(p).st_mode)
    except OSError:
        pass
    try:
        fd, tmp = _open_temp(folder, p.name)
    except OSError as err:
        raise ValueError(f"{what} {_short(p)}: cannot write in {_short(folder)} ({err.strerror})") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        if mode is not None:
            os.chmod(tmp, mode)
        _check_target(p, what)  # again, just before the rename
        os.replace(tmp, p)
    except BaseException as err:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(err, OSError):
            raise ValueError(f"{what} {_short(p)}: cannot be written ({err.strerror or err})") from None
        raise
    try:
        dfd = os.open(folder, os.O_RDONLY)
    except OSError:
        return p
    try:
        os.fsync(dfd)  # the rename itself on disk
    except OSError:
        pass
    finally:
        os.close(dfd)
    return p


def atomic_write_text(path: str | os.PathLike, text: str, what: str = "output", encoding: str = "utf-8") -> Path:
    """:func:`atomic_write_bytes` of ``text`` encoded (UTF-8 by default)."""
    return atomic_write_bytes(path, text.encode(encoding), what)


def safe_name(name: object, what: str = "name") -> str:
    """``name`` restricted to ``[A-Za-z0-9._-]``, for use inside a file name.

    Other characters (spaces, a newline, accents) become ``_``, as does a
    leading ``.`` or ``-`` (no hidden files, nothing read as a flag); the
    result is at most :data:`NAME_MAX_LENGTH` characters. Compare the result
    with the input to tell the user when it was changed.

    Raises
    ------
    ValueError
        For a non-string, an empty name, one of dots only, one with a path
        separator (``/``, ``\\``) or a NUL, or one with no letter or digit.
    """
    if not isinstance(name, str):
        raise ValueError(f"{what} must be a string, got {name!r} ({type(name).__name__})")
    if not name.strip():
        raise ValueError(f"{what} {name!r} is empty; give letters, digits, '.', '_' or '-'")
    if "/" in name or "\\" in name or "\0" in name:
        raise ValueError(f"{what} {name!r} holds a path separator or NUL; use letters, digits, '.', '_' or '-'")
    if set(name) <= {"."}:
        raise ValueError(f"{what} {name!r} is only dots; use letters, digits, '.', '_' or '-'")
    slug = _UNSAFE.sub("_", name.strip())
    slug = re.sub(r"^[.-]", "_", slug)
    if not re.search(r"[A-Za-z0-9]", slug):
        raise ValueError(f"{what} {name!r} has no letter or digit to use in a file name")
    if len(slug) > NAME_MAX_LENGTH:
        raise ValueError(f"{what} {name[:40]!r}... is {len(slug)} characters; at most {NAME_MAX_LENGTH}")
    return slug
