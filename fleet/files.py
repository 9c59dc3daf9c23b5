"""Where the commands write: folders they may replace, paths checked before any work, leftovers.

A results folder (of a run or of a study) holds a marker file, :data:`MARKER`, naming its kind. A
command writes into a folder only when it is absent, empty, or marked with the same kind, so it
never deletes files it did not write; the check comes before any planning or simulating, as does
a check that every output path can be written. Results names are single folder names, so they
cannot leave the results root. Temporary folders and files of a killed run carry the killed
process's id; the next run into the same folder or root removes those whose process is gone.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from fleet.errors import FleetError

if TYPE_CHECKING:
    import pandas as pd

MARKER = ".fleet-results"
Kind = Literal["run", "study"]
#: ``.NAME.tmp-PID``, ``.NAME.old-PID`` (a run's folder), ``.FILE.PID.tmp`` (a study's run file).
_LEFTOVER = re.compile(r"^\..+\.(?:tmp-|old-)(\d+)$|^\..+\.(\d+)\.tmp$")


class OutputError(FleetError):
    """An output path that must not or cannot be written (the message names it)."""


def check_name(name: str, what: str) -> str:
    """``name`` if it is one folder name (not empty, no separator, not hidden, not ``.``/``..``)."""
    if (
        not name
        or name in (".", "..")
        or name.startswith(".")
        or "/" in name
        or "\\" in name
        or "\0" in name
    ):
        raise ValueError(
            f"{what} {name!r} must be a single folder name (no '/', not starting with '.'): "
            "results stay inside the results folder"
        )
    return name


def claim_folder(folder: Path, kind: Kind, option: str) -> None:
    """Check that ``folder`` may be (re)written as a results folder of ``kind``.

    It may when it does not exist, is empty, or holds the :data:`MARKER` of ``kind``; and when a
    file can be created where it goes. Nothing is written or removed here except a probe file.

    Raises
    ------
    OutputError
        Naming the folder and the option that chose it (e.g. ``--out``).
    """
    folder = Path(folder)
    resolved = folder.resolve()
    here = Path.cwd().resolve()
    if resolved == here or resolved in here.parents:
        raise OutputError(
            f"{option} {folder}: is the working folder or holds it; name a results folder"
        )
    if folder.exists() or folder.is_symlink():
        if not folder.is_dir():
            raise OutputError(f"{option} {folder}: exists and is not a folder; nothing written")
        entries = sorted(p.name for p in folder.iterdir())
        if entries:
            found = folder_kind(folder) or _unmarked_kind(folder, entries)
            if found is None:
                shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
                raise OutputError(
                    f"{option} {folder}: not empty and not a results folder of fleet "
                    f"(holds {shown}; no {MARKER} file); nothing written: choose another folder "
                    "or empty it"
                )
            if found != kind:
                raise OutputError(
                    f"{option} {folder}: holds the results of a {found}, not of a {kind}; "
                    "nothing written: choose another folder"
                )
            foreign = _foreign_entries(folder, kind)
            if foreign:
                shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
                raise OutputError(
                    f"{option} {folder}: holds files fleet did not write ({shown}); nothing "
                    "written: move them out or choose another folder"
                )
        probe_in = folder
    else:
        probe_in = _existing_parent(folder, option)
    check_writable_folder(probe_in, option, folder)


#: What a study writes into its ``runs/`` and ``configs/`` (the folders a new go clears).
_STUDY_PARTS = {
    "runs": re.compile(r"^c\d{3,}-r\d{3,}\.json$"),
    "configs": re.compile(r"^c\d{3,}\.yaml$"),
}
#: Written into a run's folder later, by ``fleet dashboard`` (the page and the plotly.js it loads).
_LATER = ("dashboard", "routes", "plotly.min.js")


def _marker_lines(folder: Path) -> list[str]:
    marker = Path(folder) / MARKER
    try:
        text = marker.read_text(encoding="utf-8") if marker.is_file() else ""
    except OSError:
        return []
    return [line.strip() for line in text.splitlines() if line.strip()]


def folder_kind(folder: Path) -> str | None:
    """The kind its :data:`MARKER` names (``run`` or ``study``), None without a marker."""
    lines = _marker_lines(folder)
    return lines[0] if lines else None


#: What results folders written before the marker existed hold (all of it written by fleet).
_UNMARKED = {
    "run": (
        "run.json",
        {"events.parquet", "agv_intervals.parquet", "kpis.csv", "route_table.csv", "routes.json",
         "run.json", "traffic_waits.csv", "battery.parquet", "dashboard.html", "routes",
         "plotly.min.js"},
    ),
    "study": (
        "runs",
        {"configs", "runs", "runs.parquet", "runs.csv", "summary.parquet", "summary.csv",
         "analytic.csv", "dashboard.html", "plotly.min.js", "comparison.csv", "fleet_curve.csv",
         "traffic_factor.csv", "study.json"},
    ),
}  # fmt: skip


def _unmarked_kind(folder: Path, entries: list[str]) -> str | None:
    """The kind of an unmarked folder that holds only what a run (or a study) writes, with its
    signature file (``run.json``, ``runs/``); None for any other folder."""
    for kind, (signature, names) in _UNMARKED.items():
        if signature in entries and set(entries) <= names and not _foreign_entries(folder, kind):
            return kind
    return None


def _foreign_entries(folder: Path, kind: str) -> list[str]:
    """Entries of a marked folder that a new run or go would remove but fleet did not write.

    A run's marker lists the files the run wrote (the folder is replaced whole); a study clears
    only its ``runs/`` and ``configs/`` and the tables, so only those two folders are looked into.
    """
    if kind == "run":
        listed = set(_marker_lines(folder)[1:]) or _UNMARKED["run"][1]
        return sorted(
            name
            for p in Path(folder).iterdir()
            if (name := p.name) != MARKER and name not in listed and not name.startswith(_LATER)
        )
    foreign = []
    for part, pattern in _STUDY_PARTS.items():
        sub = Path(folder) / part
        if sub.is_dir():
            foreign += [
                f"{part}/{p.name}"
                for p in sorted(sub.iterdir())
                if not pattern.match(p.name) and not _LEFTOVER.match(p.name)
            ]
    return foreign


def mark_folder(folder: Path, kind: Kind, files: list[str] | None = None) -> None:
    """Write the marker of ``kind`` into ``folder`` (created if missing), listing ``files`` (the
    entries a run wrote: a later run replaces only a folder that holds no others)."""
    folder.mkdir(parents=True, exist_ok=True)
    text = "\n".join([kind, *sorted(files or [])]) + "\n"
    (folder / MARKER).write_text(text, encoding="utf-8")


def check_writable_folder(folder: Path, option: str, target: Path | None = None) -> None:
    """Create and remove a probe file in ``folder`` (an existing folder that ``target``, the
    path the option names, lies in or is)."""
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".fleet-probe-"):
            pass
    except OSError as exc:
        named = target if target is not None else folder
        where = "" if Path(named) == Path(folder) else f" into {folder}"
        raise OutputError(f"{option} {named}: cannot write{where} ({exc.strerror})") from None


def check_output_file(path: Path, option: str) -> None:
    """Check that the file ``path`` can be written: not a folder, and its folder writable."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{option} {path}: is a folder; give a file name")
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"{option} {path}: the file is read-only")
    check_writable_folder(_existing_parent(path, option), option, path)


def _existing_parent(path: Path, option: str) -> Path:
    """The nearest existing ancestor of ``path``; an error when it is not a folder."""
    parent = Path(path).absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{option} {path}: {parent} is a file, not a folder")
    return parent


def remove_leftovers(folder: Path, *, ours: bool = False) -> list[Path]:
    """Remove the temporary folders and files of killed processes in ``folder``; return them.

    Only names of the temporary forms the commands write, and only when the process whose id
    they carry no longer runs. Unless ``folder`` is a results folder of ours (``ours``), only
    folders that hold the :data:`MARKER` (or nothing) go: a user's own file that happens to
    have such a name is never touched.
    """
    removed: list[Path] = []
    if not Path(folder).is_dir():
        return removed
    for entry in Path(folder).iterdir():
        match = _LEFTOVER.match(entry.name)
        if match is None:
            continue
        pid = int(match.group(1) or match.group(2))
        if pid == os.getpid() or _alive(pid):
            continue
        if not ours and not _marked_or_empty(entry):
            continue
        with contextlib.suppress(OSError):
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
            removed.append(entry)
    return removed


def _marked_or_empty(entry: Path) -> bool:
    if not entry.is_dir() or entry.is_symlink():
        return False
    return (entry / MARKER).is_file() or not any(entry.iterdir())


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def read_parquet(path: Path, what: str) -> pd.DataFrame:
    """``pandas.read_parquet(path)``; a missing or unreadable file is an :class:`InputFileError`."""
    import pandas as pd
    import pyarrow as pa

    from fleet.errors import InputFileError

    try:
        return pd.read_parquet(path)
    except OSError as exc:
        if exc.strerror:  # the file system's error (missing, not permitted)
            raise InputFileError(path, "", f"cannot read {what} ({exc.strerror})") from None
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise InputFileError(path, "", f"not a readable Parquet file of {what} ({first})") from None
    except (ValueError, pa.ArrowException) as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise InputFileError(path, "", f"not a readable Parquet file of {what} ({first})") from None
