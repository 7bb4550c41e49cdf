"""The README's Python example runs as written, from the repository root."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_python_example_runs(monkeypatch):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    (code,) = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert namespace["rest"].stopped
    assert float(namespace["gradient"].mass) != 0.0


def test_readme_commands_name_files_that_exist():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    paths = re.findall(r"invrecon [a-z0-9-]+ ((?:cases|data)/\S+)", text)
    assert paths
    for path in paths:
        assert (ROOT / path).is_file(), path
