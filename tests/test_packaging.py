"""The sdist and the wheel build from a clean tree and hold what an installed etsmc needs."""

import glob
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("build")


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    p = subprocess.run([sys.executable, "-m", "build", "--sdist", "--wheel", "--outdir", str(out),
                        str(ROOT)], capture_output=True, text=True)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return out


def _wheel(dist) -> Path:
    (wheel,) = dist.glob("etsmc-*.whl")
    return wheel


@pytest.mark.slow
def test_wheel_holds_the_scenarios_py_typed_and_every_data_glob(dist):
    names = set(zipfile.ZipFile(_wheel(dist)).namelist())
    assert "etsmc/py.typed" in names
    shipped = [p.name for p in (ROOT / "src/etsmc/scenarios").glob("*.toml")]
    assert shipped and all(f"etsmc/scenarios/{n}" in names for n in shipped)
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    for pattern in config["tool"]["setuptools"]["package-data"]["etsmc"]:
        in_tree = [Path(f).relative_to(ROOT / "src").as_posix()
                   for f in glob.glob(str(ROOT / "src/etsmc" / pattern))]
        assert all(f in names for f in in_tree), (pattern, set(in_tree) - names)
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    text = zipfile.ZipFile(_wheel(dist)).read(meta).decode()
    assert "License-Expression: MIT" in text and "Classifier: Typing :: Typed" in text
    assert "Provides-Extra: tables" in text and "Provides-Extra: docs" in text
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "etsmc/cli.py" in names and not any(n.startswith("tests/") for n in names)


@pytest.mark.slow
def test_sdist_holds_the_licence_changelog_and_sources(dist):
    import tarfile

    (sdist,) = dist.glob("etsmc-*.tar.gz")
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    for needed in ("LICENSE", "README.md", "pyproject.toml", "src/etsmc/py.typed",
                   "src/etsmc/scenarios/exp1_case1.toml"):
        assert needed in names, needed


@pytest.mark.slow
def test_the_wheel_installs_and_runs(dist, tmp_path):
    site = tmp_path / "site"
    p = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index",
                        "--target", str(site), str(_wheel(dist))], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-3000:]
    env = {**os.environ, "PYTHONPATH": str(site)}
    code = ("import etsmc, etsmc.cli; from importlib import resources; "
            "print(etsmc.__file__); print(etsmc.__version__); "
            "print((resources.files('etsmc') / 'scenarios' / 'exp1_case1.toml').is_file())")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    path, version, found = p.stdout.split()
    assert Path(path).is_relative_to(site) and found == "True"
    p = subprocess.run([sys.executable, "-m", "etsmc.cli", "--version"], capture_output=True,
                       text=True, env=env, cwd=tmp_path)
    assert p.returncode == 0 and p.stdout.strip() == f"etsmc {version}"
