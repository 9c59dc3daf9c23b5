"""Writing an imported layout as an ordinary layout YAML: one line per obstacle and station.

The file starts with a comment saying where it came from (:data:`HEADER`); ``fleet layout import``
replaces only a file that starts so, never a layout written by hand.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import yaml

from fleet.files import OutputError, check_output_file

#: The first words of every file the import writes.
HEADER = "# Imported by fleet layout import"


def layout_text(data: dict[str, Any], origin: str) -> str:
    """The YAML text of a layout mapping; ``origin`` says what it was imported from."""
    lines = [
        f"{HEADER} from {origin}.",
        "# Edit the drawing and import again rather than this file.",
    ]
    for key, value in data.items():
        if key in ("obstacles", "stations") and isinstance(value, list):
            lines.append(f"{key}:" + ("" if value else " []"))
            lines += [f"  - {_flow(item)}" for item in value]
        elif isinstance(value, list):  # bounds: one line, as in the shipped layouts
            lines.append(f"{key}: {_flow(value)}")
        else:
            lines.append(yaml.safe_dump({key: value}, sort_keys=False, width=100).rstrip())
    return "\n".join(lines) + "\n"


def _flow(item: Any) -> str:
    return yaml.safe_dump(item, default_flow_style=True, sort_keys=False, width=10**6).strip()


def check_import_target(path: Path, option: str = "--out") -> None:
    """An output the import may write: absent, or a file it wrote itself (see :data:`HEADER`)."""
    path = Path(path)
    check_output_file(path, option)
    if path.exists():
        try:
            with path.open(encoding="utf-8") as f:
                first = f.readline()
        except (OSError, UnicodeDecodeError):
            first = ""
        if not first.startswith(HEADER):
            raise OutputError(
                f"{option} {path}: exists and was not written by fleet layout import; nothing "
                "written: choose another file or remove it"
            )


def write_text_atomically(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path`` and rename it: never half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
