"""Every Python block of the README runs as written (issue 16: the first one named variables it
never defined)."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _blocks():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_has_python_blocks():
    assert _blocks(), "the README shows no Python example"


def test_readme_python_blocks_run():
    for i, code in enumerate(_blocks()):
        namespace = {"__name__": f"readme_block_{i}"}
        exec(compile(code, f"README.md python block {i}", "exec"), namespace)
