"""A Ctrl-C that lands in a weakref callback or a finalizer (where Python prints "Exception
ignored" and drops it; a sweep's double Ctrl-C met it once in CI) is raised again where
marc catches it, and nothing is printed (marc.system.interrupt)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import REPO

PROBE = """
import sys, time, weakref
from marc.system.interrupt import keep_interrupts
if sys.argv[1] == "kept":
    keep_interrupts()
class A:
    pass
def callback(ref):
    raise KeyboardInterrupt          # as a Ctrl-C landing while the callback runs
a = A()
r = weakref.ref(a, callback)
try:
    del a
    t = time.monotonic()
    while time.monotonic() < t + 1.0:
        pass
    print("dropped")
except KeyboardInterrupt:
    print("raised")
"""


@pytest.mark.parametrize("mode, printed, quiet", [("kept", "raised", True),
                                                  ("python", "dropped", False)])
def test_a_ctrl_c_in_a_callback_is_raised_again_without_a_traceback(mode, printed, quiet):
    r = subprocess.run([sys.executable, "-c", PROBE, mode], capture_output=True, text=True,
                       cwd=REPO, timeout=60)
    assert r.stdout.strip() == printed, r.stdout + r.stderr
    assert ("Traceback" not in r.stderr) == quiet, r.stderr
