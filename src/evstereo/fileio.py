"""Writing files so that a crash never leaves a half-written file that looks whole.

:func:`atomic_path` writes one file through a temporary name; :func:`atomic_paths` stages
several and renames them together at the end; :func:`check_output_paths` tells, before any work
is done, whether the outputs of a command can be written at all.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from evstereo.errors import OutputPathError

PART_SUFFIX = ".part"


def check_output_path(path: str | os.PathLike[str]) -> Path:
    """Raise :class:`OutputPathError` unless a file can be written at ``path``.

    ``path`` may exist as a regular file (it will be replaced); it must not be a folder; its
    nearest existing ancestor must be a writable folder (missing folders below it are created
    when writing).

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Examples:
        >>> import tempfile, pathlib
        >>> folder = pathlib.Path(tempfile.mkdtemp())
        >>> check_output_path(folder / "new" / "out.npy").name
        'out.npy'
        >>> check_output_path(folder)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        evstereo.errors.OutputPathError: cannot write ...: it is a folder; give the path of a file...
    """
    target = Path(path)
    if target.is_dir():
        raise OutputPathError(
            f"cannot write {target}: it is a folder; give the path of a file (inside it, for "
            "instance)"
        )
    if target.name in ("", ".", ".."):
        raise OutputPathError(f"cannot write {target}: it names no file")
    _check_ancestor(target.parent, target)
    if target.exists() and not target.is_file():
        raise OutputPathError(f"cannot write {target}: it exists and is not a regular file")
    return target


def _check_ancestor(folder: Path, target: Path) -> None:
    """The nearest existing one of ``folder`` and its parents must be a writable folder."""
    ancestor = folder
    while not ancestor.exists():
        if ancestor.is_symlink():  # a dangling link: mkdir would fail on it
            raise OutputPathError(f"cannot write {target}: {ancestor} is a broken link")
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputPathError(
            f"cannot write {target}: {ancestor} is a file, not a folder; choose another path"
        )
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputPathError(f"cannot write {target}: no permission to write in {ancestor}")


def check_output_paths(*paths: str | os.PathLike[str] | None) -> list[Path]:
    """:func:`check_output_path` for each path given (None entries are skipped); also refuses
    one path named twice. Call it before a command does its work, so a bad ``--out`` costs
    nothing and no first output is written before a second one fails.

    Raises:
        OutputPathError: the first path that cannot be written, or a repeated path.
    """
    checked: list[Path] = []
    for path in paths:
        if path is None:
            continue
        target = check_output_path(path)
        if any(os.path.abspath(target) == os.path.abspath(other) for other in checked):
            raise OutputPathError(f"the output {target} is named twice; give distinct paths")
        checked.append(target)
    return checked


def check_output_folder(path: str | os.PathLike[str]) -> Path:
    """Raise :class:`OutputPathError` unless ``path`` is a folder files can be written in, or
    can be created as one (it is not a file, and no file lies on the way to it).

    Returns:
        ``path`` as a :class:`~pathlib.Path` (not created).
    """
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(f"cannot write into {folder}: it is a file, not a folder")
    _check_ancestor(folder, folder)
    return folder


def _make_parents(target: Path) -> None:
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(f"cannot create the folder of {target}: {exc}") from exc


def _temporary_beside(target: Path) -> Path:
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{target.name}.", suffix=PART_SUFFIX, dir=target.parent
        )
    except OSError as exc:
        raise OutputPathError(f"cannot write in {target.parent}: {exc}") from exc
    os.close(fd)
    return Path(tmp_name)


def _publish(tmp: Path, target: Path) -> None:
    os.chmod(tmp, 0o666 & ~_current_umask())  # mkstemp creates files readable by owner only
    try:
        os.replace(tmp, target)
    except (IsADirectoryError, NotADirectoryError, PermissionError) as exc:
        raise OutputPathError(f"cannot write {target}: {exc.strerror or exc}") from exc


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` when the block succeeds.

    The caller writes the whole file to the yielded path. When the block raises, the temporary
    file is removed and ``path`` is left as it was. Parent folders are created.

    Raises:
        OutputPathError: ``path`` cannot be written (checked before the block runs).

    Examples:
        >>> import tempfile, pathlib
        >>> target = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
        >>> with atomic_path(target) as tmp:
        ...     _ = tmp.write_text("hello")
        >>> target.read_text()
        'hello'
    """
    target = check_output_path(path)
    _make_parents(target)
    tmp = _temporary_beside(target)
    try:
        yield tmp
        _publish(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_paths(*paths: str | os.PathLike[str]) -> Iterator[list[Path]]:
    """:func:`atomic_path` for several files written together: yield one temporary path per
    output; when the block succeeds, rename them all; when it raises, remove them all.

    Every path is checked before the block runs, so a second output that cannot be written
    stops the command before the first is touched. (The renames at the end are separate
    steps; an error between them, which the checks make unlikely, leaves the outputs renamed
    so far in place.)

    Examples:
        >>> import tempfile, pathlib
        >>> folder = pathlib.Path(tempfile.mkdtemp())
        >>> with atomic_paths(folder / "a.txt", folder / "b.txt") as (a, b):
        ...     _ = a.write_text("A"), b.write_text("B")
        >>> sorted(p.name for p in folder.iterdir())
        ['a.txt', 'b.txt']
    """
    targets = check_output_paths(*paths)
    temporaries: list[Path] = []
    try:
        for target in targets:
            _make_parents(target)
            temporaries.append(_temporary_beside(target))
        yield list(temporaries)
        for tmp, target in zip(temporaries, targets, strict=True):
            _publish(tmp, target)
    except BaseException:
        for tmp in temporaries:
            tmp.unlink(missing_ok=True)
        raise


def remove_stale_parts(path: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporaries that :func:`atomic_path` left beside ``path`` when a process was
    killed while writing it (``.<name>.*.part``); return the removed paths.

    Call it only where no other process writes ``path`` at the same time (a run's checkpoint,
    which rank 0 alone writes)."""
    target = Path(path)
    if not target.parent.is_dir():
        return []
    removed = []
    for stale in target.parent.glob(f".{target.name}.*{PART_SUFFIX}"):
        if stale.is_file():
            stale.unlink(missing_ok=True)
            removed.append(stale)
    return removed


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` through :func:`atomic_path`."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through :func:`atomic_path`."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_result_files(
    out_dir: str | os.PathLike[str], name: str, result: object, markdown: str
) -> Path:
    """A results script's two files, each through :func:`write_text_atomic`: ``<name>.json``
    (``result``, indented) and ``<name>.md`` (``markdown``), in ``out_dir`` (made if missing).
    Returns the Markdown file's path."""
    import json

    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    write_text_atomic(folder / f"{name}.json", json.dumps(result, indent=2) + "\n")
    return write_text_atomic(folder / f"{name}.md", markdown)
