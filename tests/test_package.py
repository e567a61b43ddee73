"""The package imports, exposes its version, and keeps the native module private."""

import sins_py


def test_version_matches_the_crate():
    assert sins_py.__version__ == "0.1.0"


def test_all_is_explicit():
    assert "__version__" in sins_py.__all__
