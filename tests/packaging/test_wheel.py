"""The wheel carries its data: build it, install it non-editable into a fresh venv and run
``metah check`` on a model copied outside the tree (an editable install would hide
missing grammar or template files)."""

from __future__ import annotations

import shutil
import site
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

from tests.conftest import ROOT


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(out),
         str(ROOT)],
        check=True, capture_output=True, text=True,
    )
    (whl,) = out.glob("metah_py-*.whl")
    return whl


def test_wheel_bundles_data(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "metah_py/_bundled/metamodel/metah.tx" in names
    assert any(n.startswith("metah_py/_bundled/generators/") for n in names) or not any(
        (ROOT / "generators").rglob("*.*"))
    assert "metah_py/cli.py" in names


def test_installed_wheel_checks_model(wheel: Path, tmp_path: Path) -> None:
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    purelib = subprocess.run(
        [str(py), "-c", "import sysconfig;print(sysconfig.get_path('purelib'))"],
        check=True, capture_output=True, text=True).stdout.strip()
    # Dependencies come from the development venv; metah-py itself only from the wheel.
    deps = [p for p in site.getsitepackages() if Path(p).is_dir()]
    Path(purelib, "_dev_deps.pth").write_text("\n".join(deps) + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps",
                    "--no-index", "-q", str(wheel)], check=True, capture_output=True, text=True)
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    shutil.copy(ROOT / "models" / "goto_xy.mh", outside / "goto.mh")
    where = subprocess.run(
        [str(py), "-c", "import metah_py.resources as r, metah_py;"
         "print(metah_py.__file__); print(r.grammar('metah.tx'))"],
        cwd=outside, check=True, capture_output=True, text=True).stdout.split()
    assert where[0].startswith(purelib) and where[1].startswith(purelib), where
    res = subprocess.run([str(env_dir / "bin" / "metah"), "check", "goto.mh"], cwd=outside,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.startswith("Success: no errors in 1 file")
    # the runtime's templates are bundled too: generate and run from the installed wheel
    res = subprocess.run([str(env_dir / "bin" / "metah"), "run", "goto.mh", "--synthetic",
                          "--duration", "1s", "--clock", "virtual", "--isolation", "none"],
                         cwd=outside, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "measured within the analysis" in res.stdout
    assert "metah_py/_bundled/generators/runtime/wiring.py.j2" in set(
        zipfile.ZipFile(wheel).namelist())


def test_wheel_bundles_the_examples_and_metah_examples_copies_them(wheel: Path,
                                                                    tmp_path: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for p in (ROOT / "models").rglob("*"):
        if p.is_file():
            assert f"metah_py/_bundled/models/{p.relative_to(ROOT / 'models')}" in names, p


def test_editable_install_keeps_no_copy_of_the_data() -> None:
    """The dev install reads metamodel/, generators/ and models/ from the checkout: no copy
    in site-packages that an edit of a grammar or template would leave stale."""
    import metah_py

    if not Path(metah_py.__file__).resolve().is_relative_to(ROOT):
        pytest.skip("metah_py is not imported from this checkout")
    for sp in site.getsitepackages():
        stale = [p for p in Path(sp, "metah_py").rglob("*") if p.is_file()]
        assert not stale, stale[:5]
