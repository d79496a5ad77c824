"""Files: reading input text, atomic writes of one file or of a whole output directory.

Every writer of tofly builds the whole content first, then writes it to a temporary file in the
target directory and renames it over the target (``os.replace``), so a failed write never leaves a
partial or stray file behind. An output directory is built the same way (:func:`atomic_dir`). Files
are created with mode ``0o666`` and directories with ``0o777``, less the umask, as by any other tool,
and errors name the user's path, never a temporary one.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import shutil
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TypeVar

from ..errors import InvalidInputError, OutputError

__all__ = ["PathLike", "atomic_dir", "check_not_inputs", "check_out_dir", "read_text", "write_atomic"]

PathLike = str | os.PathLike

_T = TypeVar("_T")


def read_text(source: PathLike, what: str) -> str:
    """The UTF-8 text of a file (a byte-order mark dropped), or InvalidInputError naming ``what``."""
    name = repr(os.fspath(source))
    if len(name) > 4096:  # longer than any path (PATH_MAX): text taken for a path; cut it short
        name = name[:60] + "..."
    try:
        return Path(source).read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise InvalidInputError(f"cannot read {what} file {name}: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise InvalidInputError(f"{what} file {name} is not UTF-8 text: {exc}") from None


def _user_oserror(exc: OSError, path: PathLike) -> OutputError:
    """``exc`` as an :class:`OutputError` (same errno) naming the user's ``path``, not a temporary file."""
    if exc.errno is None:
        return OutputError(f"{os.fspath(path)}: {exc}")
    return OutputError(exc.errno, exc.strerror, os.fspath(path))


def _fresh(parent: Path, name: str, create: Callable[[Path], _T]) -> tuple[_T, Path]:
    """``create(p)`` on a new hidden path ``parent/.name.XXXXXXXX.tmp``; ``create`` fails if ``p`` exists.

    Not tempfile.mkstemp/mkdtemp: they create mode 0600/0700 whatever the umask, and the file or
    directory made here becomes the output.
    """
    for _ in range(100):
        path = parent / f".{name}.{secrets.token_hex(4)}.tmp"
        try:
            return create(path), path
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, "no free temporary name", os.fspath(parent / name))


def _create_file(path: Path) -> int:
    # 0o666 less the umask, as for any file a tool creates.
    return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)


def _create_dir(path: Path) -> None:
    os.mkdir(path, 0o777)  # 0o777 less the umask


def write_atomic(path: PathLike, text: str | Iterable[str]) -> None:
    """Write ``text`` (a string, or pieces of one) to ``path`` through a temporary file in the same
    directory and ``os.replace``: an error or Ctrl-C while the pieces are made leaves no file.

    Raises
    ------
    OutputError
        The file cannot be written (its errno kept, the message naming ``path``).
    """
    target = Path(path)
    try:
        fd, tmp = _fresh(target.parent, target.name, _create_file)
    except OSError as exc:
        raise _user_oserror(exc, target) from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            for piece in [text] if isinstance(text, str) else text:
                fh.write(piece)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _user_oserror(exc, target) from None
        raise


def _same_file(a: PathLike, b: PathLike) -> bool:
    """Whether ``a`` and ``b`` are the same existing file (through links, ``..`` and all)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False  # one does not exist


def check_not_inputs(outputs: Iterable[PathLike], inputs: Iterable[PathLike | None]) -> None:
    """InvalidInputError if one of ``outputs`` is one of ``inputs``: tofly never overwrites its input."""
    ins = [i for i in inputs if i is not None]
    for out in outputs:
        for i in ins:
            if _same_file(out, i):
                raise InvalidInputError(
                    f"the output {os.fspath(out)} is the input {os.fspath(i)}: tofly does not overwrite its "
                    "input; choose another output"
                )


def check_out_dir(out: PathLike, files: Iterable[str] = (), dirs: Iterable[str] = ()) -> None:
    """InvalidInputError if ``out`` is not a directory (when it exists), or if a directory is in the
    way of one of ``files`` or a non-directory in the way of one of ``dirs`` (names in ``out``).

    :func:`atomic_dir` checks this on what it finally moves; calling it first fails fast.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"the output directory {out} exists and is not a directory")
    for name in files:
        if (out / name).is_dir():
            raise InvalidInputError(f"{out / name} is a directory: a file goes there")
    for name in dirs:
        if (out / name).exists() and not (out / name).is_dir():
            raise InvalidInputError(f"{out / name} exists and is not a directory: a directory goes there")


def _existing_ancestor(path: Path) -> Path:
    path = path.absolute()
    while not path.exists():
        path = path.parent
    return path


@contextlib.contextmanager
def atomic_dir(out: PathLike, inputs: Iterable[PathLike] = ()) -> Iterator[Path]:
    """A fresh directory in which to build the output directory ``out``, moved into place on success.

    Nothing is written to ``out`` unless the body completes. Then every staged path is checked first
    (no directory where a file goes or the reverse, no input overwritten); if ``out`` does not exist,
    the staged directory is renamed to it (atomic), else each staged file replaces its namesake in
    ``out`` and other files are left alone. The staging directory is removed in any case. Files and
    directories get the modes that the umask gives.

    Raises
    ------
    InvalidInputError
        ``out`` or a name in it is in the way, or an output would overwrite one of ``inputs``.
    OutputError
        A file or directory cannot be written (naming where it was going, not the staging path).
    """
    out = Path(out)
    inputs = list(inputs)
    check_out_dir(out)
    # Staged on the same file system as the result, so that the moves are renames.
    base = out if out.is_dir() else _existing_ancestor(out.parent)
    try:
        _, tmp = _fresh(base, out.name or "out", _create_dir)
    except OSError as exc:
        raise _user_oserror(exc, out) from None
    try:
        try:
            yield tmp
        except OSError as exc:  # say where the file was going, not where it was being built
            inside = exc.filename is not None and Path(os.fsdecode(exc.filename)).is_relative_to(tmp)
            if not inside:
                raise
            raise _user_oserror(exc, out / Path(os.fsdecode(exc.filename)).relative_to(tmp)) from None
        staged = sorted(tmp.rglob("*"))  # a directory before its contents
        for src in staged:
            rel = src.relative_to(tmp)
            check_out_dir(out / rel.parent, dirs=[rel.name] if src.is_dir() else [],
                          files=[] if src.is_dir() else [rel.name])
        check_not_inputs([out / s.relative_to(tmp) for s in staged if not s.is_dir()], inputs)
        if not out.exists():
            try:
                out.parent.mkdir(parents=True, exist_ok=True)
                os.replace(tmp, out)
            except OSError as exc:
                raise _user_oserror(exc, out) from None
            return
        for src in staged:
            dst = out / src.relative_to(tmp)
            try:
                if src.is_dir():
                    dst.mkdir(exist_ok=True)
                else:
                    os.replace(src, dst)
            except OSError as exc:
                raise _user_oserror(exc, dst) from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
