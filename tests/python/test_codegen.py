"""The machine code of the step loops, read back from the release builds a user runs (the CLI
and the Python module): what the source cannot say for itself. A select stored back where it
was read (a running peak, a locked node's snap) can become an AVX2 masked store (``vmaskmovpd``
to memory), which AMD machines run slowly and the next load of that memory waits for: the
stroke-limited loop had sixteen, the semi-active one eight (issue 15). The test builds of the
Rust suite are compiled differently and never showed them, hence a check here."""

import platform
import re
import shutil
import subprocess

import pytest

import hvrs._core

# The AVX2 copies of the dispatched loops that must exist, so that a rename cannot make the
# check pass on nothing.
LOOPS = (
    "hvrs_integrator::stops::run_batch::v256",
    "hvrs_integrator::semiactive::advance_best::v256",
    "hvrs_integrator::batch::run_same::v256",
)

FUNCTION = re.compile(r"^[0-9a-f]+ <(.*)>:$")


def _masked_stores(path: str) -> tuple[set[str], list[str]]:
    """The hvrs AVX2 loops in the binary at `path`, and every masked store in them."""
    if shutil.which("objdump") is None:
        pytest.fail("objdump (binutils, which the Rust linker needs) is not on PATH")
    proc = subprocess.Popen(
        ["objdump", "-d", "--no-show-raw-insn", "-C", path],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    seen, stores, current = set(), [], ""
    for line in proc.stdout:
        m = FUNCTION.match(line.rstrip("\n"))
        if m:
            current = m.group(1)
            if current.startswith("hvrs_integrator::") and current.endswith("::v256"):
                seen.add(current)
            continue
        if current not in seen:
            continue
        parts = line.split("\t")
        ins = parts[1].strip() if len(parts) > 1 else ""
        # `vmaskmovpd %ymmA,%ymmB,mem` stores; `vmaskmovpd mem,%ymmA,%ymmB` loads (cheap).
        if re.match(r"vmaskmovp[sd] %ymm\d+,%ymm\d+,.*\)$", ins):
            stores.append(f"{current}: {ins}")
    assert proc.wait() == 0, f"objdump failed on {path}"
    return seen, stores


@pytest.mark.skipif(platform.machine() != "x86_64", reason="x86-64 machine code")
@pytest.mark.parametrize("which", ["cli", "module"])
def test_no_avx2_copy_of_a_loop_stores_through_a_mask(which, hvrs_bin):
    path = hvrs_bin if which == "cli" else hvrs._core.__file__
    seen, stores = _masked_stores(path)
    missing = [f for f in LOOPS if f not in seen]
    assert not missing, f"{missing} not in {path} (seen: {sorted(seen)})"
    assert not stores, f"{len(stores)} masked stores in AVX2 loops of {path}:\n" + "\n".join(stores)
