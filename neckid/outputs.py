"""Safe output folders and files: what every command that writes goes through.

The rules, in the order they are checked:

1. **The source is never inside what a command replaces.** A command's inputs
   (its ``--run``, ``--data``, ``--config``, the log it reads) may not lie in,
   be, or contain its output: ``export --run runs/best --out runs`` and
   ``--out .`` around the run are refused.
2. **A folder neckid wrote carries a marker**, :data:`MARKER_NAME`, a JSON file
   naming the command, the time and every file the command wrote (paths relative
   to the folder). A folder is *neckid's own* when it holds such a marker.
3. **Nothing neckid did not write is replaced or removed.** An existing file
   where a folder is wanted is refused (``--force`` does not change that: the
   file is not neckid's). A non-empty folder without a marker, or one written by
   another command, is refused unless ``force``; with ``force`` neckid adds its
   files next to the foreign ones and replaces only files its marker lists. A
   result file whose name a foreign file already holds is refused even then.
4. **Results are written under a temporary sibling name and renamed into
   place** (``DIR.tmp-XXXX`` for folders, ``.NAME.tmp-XXXX`` for files), so a
   failure or Ctrl-C leaves the old result or nothing, never half of one. A
   folder that holds foreign files (the ``force`` case) is updated file by file,
   each file atomically.

Training writes its checkpoint while it runs, so a run folder is prepared with
the same checks and updated in place (:func:`output_folder` with
``in_place=True``): every file it creates is listed in its marker, even when the
run is interrupted.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

from neckid.errors import InputError

__all__ = ["MARKER_NAME", "OutputPlan", "check_output_folder", "output_folder", "output_file", "read_marker",
           "check_sources", "staged_subfolder", "write_text_atomic"]

#: The marker file of a folder neckid wrote (JSON: command, time, files).
MARKER_NAME = ".neckid-output"


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _usual_mode(path: Path, folder: bool = False) -> None:
    """mkstemp/mkdtemp create private (0600/0700) entries; give the result the mode a
    plain ``open``/``mkdir`` would have had under the user's umask."""
    os.chmod(path, (0o777 if folder else 0o666) & ~_umask())


def _rel_files(folder: Path) -> set[str]:
    """Every file (and symlink) under ``folder``, relative POSIX paths; not following links."""
    out: set[str] = set()
    for root, dirs, files in os.walk(folder, followlinks=False):
        base = Path(root)
        # A symlink to a folder is listed by os.walk under dirs; it is an entry, not a tree.
        for name in files + [d for d in dirs if (base / d).is_symlink()]:
            out.add((base / name).relative_to(folder).as_posix())
    return out


def read_marker(folder: str | Path) -> dict | None:
    """The marker of ``folder`` (dict), or None when it has none or the marker is unreadable.

    An unreadable marker counts as none: the folder is then treated as foreign,
    which errs on the side of not removing anything."""
    path = Path(folder) / MARKER_NAME
    if not path.is_file() or path.is_symlink():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(data, dict) or not isinstance(data.get("files"), list):
        return None
    if not all(isinstance(f, str) for f in data["files"]) or not isinstance(data.get("command"), str):
        return None
    return data


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary sibling and a rename (never half a file)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        _usual_mode(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _marker_text(command: str, files: Iterable[str]) -> str:
    import neckid

    return json.dumps({
        "command": command,
        "neckid_version": getattr(neckid, "__version__", "unknown"),
        "written_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "files": sorted(f for f in files if f != MARKER_NAME),
    }, indent=2) + "\n"


def _is_within(inner: Path, outer: Path) -> bool:
    return inner == outer or outer in inner.parents


def check_sources(out: str | Path, sources: Iterable[tuple[str, str | Path | None]],
                  option: str = "--out") -> None:
    """Refuse an output that is, contains or lies inside one of ``sources``.

    ``sources`` are ``(option name, path)`` pairs (None paths are skipped), so the
    message names both options, e.g. ``--out runs contains the source --run runs/best``.
    """
    o = Path(out).resolve()
    for name, src in sources:
        if src is None:
            continue
        s = Path(src).resolve()
        if _is_within(s, o):
            raise InputError(f"{option} {str(out)!r} contains the source {name} {str(src)!r}: "
                             "choose an output outside it")
        if _is_within(o, s):
            raise InputError(f"{option} {str(out)!r} lies inside the source {name} {str(src)!r}: "
                             "choose an output outside it")


@dataclass
class OutputPlan:
    """What :func:`output_folder` found at the target and decided (read-only for callers)."""

    path: Path              #: the folder as the user named it
    command: str            #: e.g. "neckid export"
    existed: bool           #: the folder existed (possibly empty)
    owned: set[str]         #: files the old marker lists (neckid's own, replaceable)
    foreign: set[str]       #: files present that no marker lists (never touched)
    option: str = "--out"


def _plan(path: str | Path, command: str, force: bool,
          sources: Iterable[tuple[str, str | Path | None]], option: str) -> OutputPlan:
    p = Path(path)
    check_sources(p, sources, option)
    if p.is_symlink() or (p.exists() and not p.is_dir()):
        raise InputError(f"{option} {str(path)!r} is an existing file, not a folder: neckid never "
                         "replaces a file it did not write (choose a new folder name)")
    if not p.exists():
        return OutputPlan(p, command, False, set(), set(), option)
    present = _rel_files(p)
    marker = read_marker(p)
    owned = set(marker["files"]) & present if marker else set()
    foreign = present - owned - ({MARKER_NAME} if marker else set())
    if not force:
        if marker is None and present:
            n = len(present)
            raise InputError(
                f"{option} {str(path)!r} is a non-empty folder neckid did not write "
                f"({n} file{'s' if n != 1 else ''}, e.g. {sorted(present)[0]!r}): choose a new or "
                "empty folder, or pass --force to add neckid's files beside them (none is replaced)")
        if marker is not None and marker["command"] != command:
            raise InputError(
                f"{option} {str(path)!r} holds the output of '{marker['command']}', not of "
                f"'{command}': choose another folder, or pass --force to replace it")
    return OutputPlan(p, command, True, owned, foreign, option)


def _remove_owned(folder: Path, files: Iterable[str]) -> None:
    """Unlink exactly ``files`` (relative to ``folder``) and then the folders left empty."""
    dirs: set[Path] = set()
    for rel in files:
        f = folder / rel
        if f.is_symlink() or f.is_file():
            f.unlink()
        dirs.update(parent for parent in f.relative_to(folder).parents if parent != Path("."))
    for d in sorted(dirs, key=lambda d: len(d.parts), reverse=True):
        try:
            (folder / d).rmdir()
        except OSError:  # not empty: it holds a file neckid did not write
            pass


def _collisions(plan: OutputPlan, new_files: Iterable[str]) -> list[str]:
    """New result files whose place a foreign file (or a foreign file as a parent) holds."""
    bad = []
    for rel in new_files:
        parts = Path(rel).parts
        prefixes = {Path(*parts[:k]).as_posix() for k in range(1, len(parts) + 1)}
        if prefixes & plan.foreign:
            bad.append(rel)
    return bad


def _only_owned_there(p: Path, owned: set[str]) -> bool:
    """True when removing ``owned`` (and the marker) would leave ``p`` empty: no foreign
    file and no folder that holds none of neckid's files (an empty folder of the user's)."""
    if _rel_files(p) - owned - {MARKER_NAME}:
        return False
    needed = {Path(f).parent.as_posix() for f in owned}
    ancestors = {Path(*Path(d).parts[:k]).as_posix() for d in needed if d != "."
                 for k in range(1, len(Path(d).parts) + 1)}
    for root, dirs, _ in os.walk(p):
        for d in dirs:
            if (Path(root) / d).relative_to(p).as_posix() not in ancestors:
                return False
    return True


def _install(plan: OutputPlan, work: Path) -> None:
    # The folder may have changed while the command ran: look again.
    plan = _plan(plan.path, plan.command, True, (), plan.option)
    p = plan.path
    new_files = _rel_files(work) - {MARKER_NAME}
    bad = _collisions(plan, new_files)
    if bad:
        raise InputError(f"{plan.option} {str(p)!r}: the result file {bad[0]!r} would replace a file "
                         "neckid did not write there; nothing was changed (choose another folder)")
    (work / MARKER_NAME).write_text(_marker_text(plan.command, new_files))
    _usual_mode(work, folder=True)
    if not plan.existed:
        os.rename(work, p)
        return
    cwd = Path.cwd().resolve()
    swap = _only_owned_there(p, plan.owned) and not _is_within(cwd, p.resolve())
    if swap:
        # Only neckid's own files are there: swap the folders, then remove the old one.
        old = Path(tempfile.mkdtemp(prefix=f"{p.resolve().name}.old-", dir=p.resolve().parent))
        old.rmdir()
        os.rename(p, old)
        os.rename(work, p)
        _remove_owned(old, plan.owned | {MARKER_NAME})
        try:
            old.rmdir()
        except OSError:  # something appeared there meanwhile; it is left, not deleted
            pass
        return
    # Foreign files stay where they are: move each result file in atomically.
    for rel in sorted(new_files):
        dst = p / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        os.replace(work / rel, dst)
    _remove_owned(p, plan.owned - new_files)
    os.replace(work / MARKER_NAME, p / MARKER_NAME)
    _rmtree_empty(work)


def _rmtree_empty(folder: Path) -> None:
    """Remove ``folder`` if only empty folders remain in it (never a file)."""
    for root, dirs, files in os.walk(folder, topdown=False):
        for d in dirs:
            try:
                (Path(root) / d).rmdir()
            except OSError:
                pass
    try:
        folder.rmdir()
    except OSError:
        pass


def _discard(work: Path) -> None:
    """Remove a temporary folder neckid created and wrote alone."""
    if work.is_dir() and not work.is_symlink():
        _remove_owned(work, _rel_files(work))
        _rmtree_empty(work)


def check_output_folder(path: str | Path, *, command: str, force: bool = False,
                        sources: Iterable[tuple[str, str | Path | None]] = (),
                        option: str = "--out") -> None:
    """Apply :func:`output_folder`'s refusals now, creating nothing: commands call it
    before long work, so a refused ``--out`` costs no computation."""
    _plan(path, command, force, sources, option)


@contextmanager
def output_folder(path: str | Path, *, command: str, force: bool = False,
                  sources: Iterable[tuple[str, str | Path | None]] = (), option: str = "--out",
                  in_place: bool = False, keep: bool = False,
                  writes: Iterable[str] = ()) -> Iterator[Path]:
    """Prepare the output folder ``path`` and yield the folder to write into.

    Args:
        path: the output folder the user named.
        command: the command writing it, e.g. ``"neckid export"`` (stored in the marker;
            a folder written by another command needs ``force``).
        force: accept a non-empty foreign folder (neckid's files are added beside the
            others) or one written by another command.
        sources: ``(option, path)`` pairs of the command's inputs (module rule 1).
        option: the option name used in messages.
        in_place: yield ``path`` itself (created if needed) instead of a temporary
            folder; the marker is written at the start and again at the end, listing every
            file created since, also when the block raises (training's checkpoints).
        keep: with ``in_place``, keep neckid's old files (``--resume``); otherwise they
            are removed before the block runs.
        writes: with ``in_place``, the files and folders the block will write (relative):
            one that a foreign file holds is refused before anything is written.

    Without ``in_place`` the block writes into ``DIR.tmp-XXXX``; on success the result
    replaces ``path`` (module rule 4); on any exception, Ctrl-C included, the
    temporary folder is removed and ``path`` is left as it was.

    Raises:
        InputError: one of the module's rules refuses the output.
    """
    plan = _plan(path, command, force, sources, option)
    p = plan.path
    parent = p.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    if in_place:
        taken = [w for w in writes if _collisions(plan, [w]) or
                 any(f == w or f.startswith(w.rstrip("/") + "/") for f in plan.foreign)]
        if taken:
            raise InputError(f"{option} {str(p)!r}: {taken[0]!r} there is not neckid's; it would be "
                             "replaced (choose another folder)")
        p.mkdir(exist_ok=True)
        if not keep:
            _remove_owned(p, plan.owned)
        # The marker is written first, so an interrupted run is still known as neckid's.
        before = set(plan.foreign)
        kept = plan.owned if keep else set()
        write_text_atomic(p / MARKER_NAME, _marker_text(command, kept))
        try:
            yield p
        finally:
            ours = (_rel_files(p) - before) | (kept & _rel_files(p))
            ours.discard(MARKER_NAME)
            if not plan.existed and not ours and not before:
                # Refused before anything was written: leave no folder behind.
                (p / MARKER_NAME).unlink(missing_ok=True)
                _rmtree_empty(p)
            else:
                write_text_atomic(p / MARKER_NAME, _marker_text(command, ours))
        return
    work = Path(tempfile.mkdtemp(prefix=f"{p.resolve().name}.tmp-", dir=parent))
    try:
        yield work
        _install(plan, work)
    except BaseException:
        _discard(work)
        raise


@contextmanager
def staged_subfolder(folder: str | Path) -> Iterator[Path]:
    """Write the sub-folder ``folder`` of an in-place output (a run's ``model/``) under a
    temporary sibling name and rename it into place, so it is whole or absent.

    An older ``folder`` is moved aside and only the files the parent's marker lists are
    removed from it (a file neckid did not write stays, in the moved-aside folder).
    """
    dst = Path(folder)
    work = Path(tempfile.mkdtemp(prefix=f".{dst.name}.tmp-", dir=dst.parent))
    try:
        yield work
    except BaseException:
        _discard(work)
        raise
    _usual_mode(work, folder=True)
    if not dst.exists():
        os.rename(work, dst)
        return
    marker = read_marker(dst.parent)
    listed = set(marker["files"]) if marker else set()
    prefix = dst.name + "/"
    old = Path(tempfile.mkdtemp(prefix=f".{dst.name}.old-", dir=dst.parent))
    old.rmdir()
    os.rename(dst, old)
    os.rename(work, dst)
    # Only entries that are really files under it (a marker naming '../x' removes nothing).
    _remove_owned(old, {f[len(prefix):] for f in listed if f.startswith(prefix)} & _rel_files(old))
    _rmtree_empty(old)


@contextmanager
def output_file(path: str | Path, *, command: str, force: bool = False,
                sources: Iterable[tuple[str, str | Path | None]] = (),
                option: str = "--out", keep_partial: bool = False) -> Iterator[Path]:
    """Prepare the single output file ``path`` and yield a temporary sibling to write.

    An existing folder is refused (a file is never written into it); an existing
    file is refused unless ``force``; a source is never the output. On success
    the temporary file is renamed onto ``path`` (atomic); on any exception it is
    removed and ``path`` is left as it was. ``command`` names the writer in messages.

    ``keep_partial``: a writer that closes its file honestly when interrupted (the
    MCAP recorder writes how many poses it recorded) has that partial file renamed
    into place too, when it is not empty.

    Raises:
        InputError: the output is refused.
    """
    p = Path(path)
    check_sources(p, sources, option)
    if p.is_dir():
        raise InputError(f"{option} {str(path)!r} is a folder: {command} writes one file; "
                         "give a file name")
    if (p.exists() or p.is_symlink()) and not force:
        raise InputError(f"{option} {str(path)!r} already exists: {command} never overwrites a "
                         "file unless --force")
    if not p.parent.is_dir():
        raise InputError(f"{option} {str(path)!r}: folder {str(p.parent)!r} does not exist")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{p.name}.tmp-", dir=p.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        _usual_mode(tmp)
        os.replace(tmp, p)
    except BaseException:
        if keep_partial and tmp.is_file() and tmp.stat().st_size > 0:
            _usual_mode(tmp)
            os.replace(tmp, p)
        else:
            tmp.unlink(missing_ok=True)
        raise
