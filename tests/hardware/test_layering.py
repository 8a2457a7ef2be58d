"""The hardware layer depends on the plant interface's neighbours only: importing all of it
loads neither models, twin, logs, datasets nor the CLI (checked in a fresh interpreter)."""

import json
import subprocess
import sys


def test_hardware_imports_nothing_above_or_beside_it():
    code = ("import json, sys, pkgutil, importlib, neckid.hardware as h\n"
            "for m in pkgutil.iter_modules(h.__path__): importlib.import_module('neckid.hardware.' + m.name)\n"
            "print(json.dumps(sorted(n for n in sys.modules if n.startswith('neckid.'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = json.loads(out.stdout)
    for forbidden in ("neckid.models", "neckid.twin", "neckid.logs", "neckid.datasets", "neckid.cli",
                      "neckid.search", "neckid.report"):
        assert not [n for n in loaded if n == forbidden or n.startswith(forbidden + ".")], forbidden
    assert "neckid.hardware.neck" in loaded
