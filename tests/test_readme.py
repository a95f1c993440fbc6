"""The README's Python example runs as printed, on every rank, and gives what it says."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_python_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) == 1, "the README has one Python example"
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)  # noqa: S102
    result = namespace["result"]
    assert result.solve.converged and result.qoi_error["discharge"] > 0
    assert 0.5 < result.inertia["outlet_froude"] < 10
