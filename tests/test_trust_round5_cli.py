"""Round 5 of issue 24 (an attacker's trial of the round-4 fixes), the cases outside the
study files: Dask addresses that cannot be one, and marc frf bands at their edges."""

from __future__ import annotations

import pytest

from conftest import REPO, marc_main

SWEEP = f"name: sw\nbase: {REPO / 'scenarios' / 'pid_ideal.yaml'}\naxes: {{plant.J: [0.002]}}\n"


@pytest.mark.parametrize("address", ["tcp://[:::1]:8786", "tcp://[::1", "/path/to/sock",
                                     "tcp://user:pw@127.0.0.1:8786",
                                     "tcp://127.0.0.1:8786/extra", "inproc://x/1/2",
                                     "tcp://" + "h" * 300 + ":8786"])
def test_an_address_that_cannot_be_a_schedulers_is_exit_2_at_once(tmp_path, address):
    (tmp_path / "sw.yaml").write_text(SWEEP)
    r = marc_main("sweep", tmp_path / "sw.yaml", "--dask", address, "--out", tmp_path / "o")
    assert r.returncode == 2, r.stdout + r.stderr
    line, = r.stderr.strip().splitlines()
    assert line.startswith("marc: error: --dask: ") and "is not an address" in line, line
    assert not (tmp_path / "o").exists()
