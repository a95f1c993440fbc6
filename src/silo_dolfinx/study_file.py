"""Study files: a grid of scene parameters in TOML, validated before any mesh is built.

A study file has three tables::

    [study]                     # how to run
    case = "hopper"             # silo or hopper (or put "case" in [grid])
    outputs = "csv,summary"     # what each run writes into its folder
    error_bar = "auto"          # auto, on, off (as --error-bar)

    [fixed]                     # parameters of every run (any option, names with underscores)
    refinement = 2
    kinematics = "axisymmetric"

    [grid]                      # the runs are the product of these
    half_angle_deg = {start = 5.0, stop = 45.0, num = 9}   # num values, both ends included
    phi_wall = [10.0, 20.0, 30.0]                          # a list
    outlet_radius = {start = 0.05, stop = 0.25, step = 0.05}  # stop included if on the step

    [zip]                       # one more axis of the product: these vary together
    fill_height = [0.06, 0.12, 0.24]                       # lists of one length
    n_height = [6, 12, 24]

Every run's scene is built (and so validated) when the file is read: a parameter out of range,
an unknown name or a malformed range is an error naming the study file, the run and the flag.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .cases import CASES, case_scene
from .error_bar import MODES
from .errors import RangeError
from .outdir import OUTPUTS, check_outputs
from .scene import Scene

TABLES = ("study", "fixed", "grid", "zip")
STUDY_KEYS = ("case", "outputs", "error_bar", "name")


class StudyFileError(ValueError):
    """A study file that cannot be run; the message names the file and what is wrong."""


@dataclass(frozen=True)
class Run:
    """One run of a study: its index, parameters (grid values first) and validated scene."""

    index: int
    case: str
    params: dict
    grid: dict
    scene: Scene

    @property
    def name(self) -> str:
        """Folder name of the run: its index and its grid values."""
        parts = [f"{k}={_short(v)}" for k, v in self.grid.items()]
        return f"{self.index:04d}" + ("_" + "_".join(parts) if parts else "")


@dataclass(frozen=True)
class Study:
    """A parsed study file."""

    path: Path
    name: str
    outputs: tuple[str, ...]
    error_bar: str
    runs: list[Run]
    text: str


def _short(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _values(path: Path, key: str, spec) -> list:
    """The values of one grid entry: a list, or a {start, stop, num|step} range."""
    where = f"{path}: [grid] {key}"
    if isinstance(spec, list):
        if not spec:
            raise StudyFileError(f"{where}: an empty list")
        return spec
    if not isinstance(spec, dict):
        raise StudyFileError(f"{where}: give a list or a table {{start, stop, num or step}}")
    unknown = set(spec) - {"start", "stop", "num", "step"}
    if unknown or not {"start", "stop"} <= set(spec) or ("num" in spec) == ("step" in spec):
        raise StudyFileError(
            f"{where} = {spec!r}: a range needs start, stop and one of num or step"
        )
    start, stop = float(spec["start"]), float(spec["stop"])
    if "num" in spec:
        num = spec["num"]
        if not (isinstance(num, int) and num >= 1):
            raise StudyFileError(f"{where}: num = {num!r} is out of range: allowed an integer >= 1")
        if num == 1:
            return [start]
        return [start + (stop - start) * i / (num - 1) for i in range(num)]
    step = float(spec["step"])
    if not (math.isfinite(step) and step != 0 and (stop - start) / step >= 0):
        raise StudyFileError(f"{where}: step = {step!r} does not go from start to stop")
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    return [start + i * step for i in range(count)]


def _zipped(path: Path, table: dict, grid_keys: set) -> list[dict]:
    """The [zip] table as one axis: the i-th values of every list, together."""
    lengths = {k: len(v) if isinstance(v, list) else -1 for k, v in table.items()}
    if min(lengths.values()) < 1 or len(set(lengths.values())) != 1:
        raise StudyFileError(f"{path}: [zip] needs non-empty lists of one length, got {lengths}")
    both = sorted(set(table) & grid_keys)
    if both:
        raise StudyFileError(f"{path}: {both} in both [grid] and [zip]")
    n = next(iter(lengths.values()))
    return [{k: v[i] for k, v in table.items()} for i in range(n)]


def read_study(path: str | Path) -> Study:
    """Read, expand and validate a study file (no mesh is built).

    Raises:
        StudyFileError: the file is missing, not TOML, has unknown tables or keys, a
            malformed range, or a run whose scene is invalid (the message names the flag).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise StudyFileError(f"study file {str(path)!r} cannot be read: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyFileError(f"{path}: not a valid TOML file: {exc}") from None
    unknown = sorted(set(data) - set(TABLES))
    if unknown:
        raise StudyFileError(f"{path}: unknown table(s) {unknown}; allowed {list(TABLES)}")
    study, fixed, grid, zipped = (data.get(t, {}) for t in TABLES)
    bad = sorted(set(study) - set(STUDY_KEYS))
    if bad:
        raise StudyFileError(f"{path}: unknown key(s) {bad} in [study]; allowed {STUDY_KEYS}")
    outputs = tuple(s for s in str(study.get("outputs", "csv,summary")).split(",") if s)
    try:
        check_outputs(outputs)
    except ValueError:
        raise StudyFileError(
            f"{path}: [study] outputs = {study.get('outputs')!r} is out of range: allowed a "
            f"comma-separated subset of {','.join(OUTPUTS)}"
        ) from None
    error_bar = study.get("error_bar", "auto")
    if error_bar not in MODES:
        raise StudyFileError(
            f"{path}: [study] error_bar = {error_bar!r} is out of range: allowed one of {MODES}"
        )
    axes = {k: _values(path, k, v) for k, v in grid.items()}
    if zipped:
        axes["__zip__"] = _zipped(path, zipped, set(axes))
    if "case" not in study and "case" not in axes and "case" not in fixed:
        raise StudyFileError(f'{path}: no case: set [study] case = "silo" or "hopper"')
    runs = []
    keys = list(axes)
    for index, combo in enumerate(itertools.product(*(axes[k] for k in keys))):
        point = dict(zip(keys, combo, strict=True))
        point.update(point.pop("__zip__", {}))
        params = {**fixed, **point}
        case = params.pop("case", study.get("case"))
        where = f"{path}: run {index} ({', '.join(f'{k} = {_short(v)}' for k, v in point.items())})"
        if case not in CASES:
            raise StudyFileError(
                f"{where}: case = {case!r} is out of range: allowed {sorted(CASES)}"
            )
        try:
            scene = case_scene(case, **params)
        except RangeError as exc:
            raise StudyFileError(f"{where}: {exc.for_command_line()}") from None
        except (ValueError, TypeError, FileNotFoundError) as exc:
            raise StudyFileError(f"{where}: {exc}") from None
        runs.append(Run(index, case, {"case": case, **params}, point, scene))
    name = str(study.get("name", path.stem))
    return Study(path, name, outputs, error_bar, runs, text)
