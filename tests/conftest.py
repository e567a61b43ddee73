"""Shared fixtures of the Python tests."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def lasergyro_path() -> pathlib.Path:
    """The shared real recording (``$SINS_DATA_DIR/psins-lasergyro/lasergyro.imu``, default
    ``../shared/data``); under ``CI=true`` a missing file is a failure, otherwise a skip."""
    data = pathlib.Path(os.environ.get("SINS_DATA_DIR", ROOT.parent / "shared" / "data"))
    path = data / "psins-lasergyro" / "lasergyro.imu"
    if not path.exists():
        if os.environ.get("CI") == "true":
            pytest.fail(f"{path} is missing (CI=true)")
        pytest.skip(f"{path} not found; set SINS_DATA_DIR")
    return path


@pytest.fixture(scope="session")
def sins_bin() -> str:
    """The ``sins`` binary: ``$SINS_BIN``, else ``cargo build --release -p sins-cli --bin sins``
    (respecting ``$CARGO_TARGET_DIR``)."""
    if os.environ.get("SINS_BIN"):
        return os.environ["SINS_BIN"]
    subprocess.run(
        ["cargo", "build", "--release", "-p", "sins-cli", "--bin", "sins"], cwd=ROOT, check=True
    )
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    return str(target / "release" / "sins")
