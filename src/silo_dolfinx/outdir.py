"""The results folder: what a run may replace, checked before any mesh is built.

A run writes its results into a hidden sibling folder and moves it into place when complete
(:func:`silo_dolfinx.io.write_results`). It replaces an existing ``--out`` only if that is an
empty folder or a results folder of this program, marked by the file :data:`MARKER`; anything
else is refused, so that a run never deletes what it did not create.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

#: What a run can write (``--outputs``).
OUTPUTS = ("csv", "summary", "fields", "plots")
#: The file that marks a folder as results of silo-dolfinx (written into every results folder).
MARKER = ".silo-dolfinx-results"


def replaceable(out: Path) -> bool:
    """True if ``out`` does not exist, is an empty folder, or is a results folder of ours.

    Ours: it holds :data:`MARKER`, or (results of versions before the marker) a summary.json
    that names silo_dolfinx among its versions.
    """
    if not out.exists():
        return True
    if not out.is_dir():
        return False
    if not any(out.iterdir()) or (out / MARKER).is_file():
        return True
    try:
        summary = json.loads((out / "summary.json").read_text())
        return "silo_dolfinx" in summary.get("versions", {})
    except (OSError, ValueError, AttributeError):
        return False


def check_outputs(outputs: tuple[str, ...]) -> None:
    """Raise ValueError (naming --outputs) unless ``outputs`` is a non-empty subset of OUTPUTS."""
    if not outputs or any(o not in OUTPUTS for o in outputs):
        raise ValueError(
            f"--outputs {','.join(outputs)!r} is out of range: allowed a comma-separated "
            f"non-empty subset of {','.join(OUTPUTS)}"
        )


def check_out(out: str | Path, outputs: tuple[str, ...], mesh: str | Path | None = None) -> None:
    """Raise ValueError (naming the flag) if a run could not or must not write ``out``.

    Args:
        out: the output folder the user gave (``--out``).
        outputs: what to write (``--outputs``), a subset of :data:`OUTPUTS`.
        mesh: the input mesh, if any: it must not lie inside ``out``.
    """
    check_outputs(outputs)
    out = Path(out).resolve()
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is an existing file, not a folder: give a folder")
    if mesh is not None and out in Path(mesh).resolve().parents:
        raise ValueError(
            f"--out {str(out)!r} holds the input mesh --mesh {str(mesh)!r}; a run replaces its "
            "output folder: give another --out"
        )
    if not replaceable(out):
        raise ValueError(
            f"--out {str(out)!r} exists and is not a results folder of silo-dolfinx (it has no "
            f"{MARKER} file): a run would replace it and everything in it; give a new or empty "
            "folder, or remove this one yourself"
        )
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"--out {str(out)!r} cannot be written: {str(parent)!r} is not writable")
