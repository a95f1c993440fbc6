"""The results folder: what a run may replace, checked before any mesh is built.

A run writes its results into a hidden sibling folder and moves it into place when complete
(:func:`silo_dolfinx.io.write_results`). It replaces an existing ``--out`` only if that is an
empty folder or a results folder of this program, marked by the file :data:`MARKER`; anything
else is refused, so that a run never deletes what it did not create.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

#: What a run can write (``--outputs``).
OUTPUTS = ("csv", "summary", "fields", "plots")
#: The file that marks a folder as results of silo-dolfinx (written into every results folder).
MARKER = ".silo-dolfinx-results"
#: Hidden folders this process is writing (a run's results before they move into place): what
#: an interrupt removes (:func:`remove_partials`).
PARTIAL: set[Path] = set()


def partial_folder(out: Path) -> Path:
    """Make the hidden sibling ``.NAME.partial-XXXXXXXX`` a run writes into; it is recorded."""
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    PARTIAL.add(tmp)
    return tmp


def remove_partials() -> None:
    """Remove the partial folders this process made and has not moved into place."""
    while PARTIAL:
        shutil.rmtree(PARTIAL.pop(), ignore_errors=True)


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
    given = str(out)
    try:
        out = Path(out).resolve()
    except (OSError, RuntimeError) as exc:  # a symlink loop: RuntimeError before Python 3.13
        raise ValueError(f"--out {given!r} cannot be resolved: {exc}") from None
    try:
        _check_resolved(out, given, mesh)
    except OSError as exc:  # e.g. a name longer than the file system allows
        raise ValueError(f"--out {given!r} cannot be written: {exc.strerror}") from None


def _check_resolved(out: Path, given: str, mesh) -> None:
    """The checks of :func:`check_out` on the resolved path (OSError passes through)."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {given!r} is an existing file, not a folder: give a folder")
    if mesh is not None and out in Path(mesh).resolve().parents:
        raise ValueError(
            f"--out {given!r} holds the input mesh --mesh {str(mesh)!r}; a run replaces its "
            "output folder: give another --out"
        )
    if not replaceable(out):
        raise ValueError(
            f"--out {given!r} exists and is not a results folder of silo-dolfinx (it has no "
            f"{MARKER} file): a run would replace it and everything in it; give a new or empty "
            "folder, or remove this one yourself"
        )
    probe_writable(out, given)


def probe_writable(out: Path, given: str) -> None:
    """Create, then remove, what a run creates: the missing parents, the hidden partial folder.

    A run writes into ``.NAME.partial-XXXXXXXX`` beside ``out`` and renames it (see
    :func:`silo_dolfinx.io.write_results`). The same names are made inside a probe folder in
    the nearest existing ancestor, so a read-only or virtual file system (/proc), a missing
    permission or a name too long is found before any mesh is built. Only the probe, which
    this function created, is removed.

    Raises:
        ValueError: naming ``--out`` as the user gave it (``given``) and the reason.
    """
    anchor, missing = out.parent, []
    while not anchor.exists():
        missing.append(anchor.name)
        anchor = anchor.parent
    try:
        probe = Path(tempfile.mkdtemp(prefix=".silo-dolfinx-probe-", dir=anchor))
    except OSError as exc:
        raise ValueError(
            f"--out {given!r} cannot be written: no folder can be made in {str(anchor)!r} "
            f"({exc.strerror})"
        ) from None
    try:
        inner = probe.joinpath(*reversed(missing))
        inner.mkdir(parents=True, exist_ok=True)
        tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=inner)
        (inner / out.name).mkdir()
    except OSError as exc:
        raise ValueError(f"--out {given!r} cannot be written: {exc.strerror}") from None
    finally:
        shutil.rmtree(probe, ignore_errors=True)
