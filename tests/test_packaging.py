"""The package as pyproject.toml ships it: every package listed, the priors inside it."""

import tomllib
from importlib import resources
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_of_the_source_tree_is_listed():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(path.parent.relative_to(ROOT).parts) for path in (ROOT / "invrecon").rglob("__init__.py")
    }
    assert found | {"invrecon.priors"} == listed


def test_priors_are_read_from_the_installed_package():
    files = {p.name for p in resources.files("invrecon.priors").iterdir()}
    assert {
        "crush_stiffness.csv",
        "friction.csv",
        "impact.csv",
        "yaw_inertia.csv",
        "pole_stiffness.csv",
    } <= files
    shipped = sorted(p.name for p in (ROOT / "priors").glob("*.csv"))
    assert sorted(f for f in files if f.endswith(".csv")) == shipped
