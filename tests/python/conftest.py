import os
import shutil
import subprocess

import pytest


@pytest.fixture(scope="session")
def hvrs_bin() -> str:
    """The CLI built by scripts/test-python.sh (or found on PATH)."""
    path = os.environ.get("HVRS_BIN") or shutil.which("hvrs")
    if not path:
        pytest.fail("HVRS_BIN is not set: run the suite through scripts/test-python.sh")
    return path


def run_cli(hvrs_bin, *args, **kw):
    return subprocess.run([hvrs_bin, *args], capture_output=True, text=True, **kw)
