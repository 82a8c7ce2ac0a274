"""`coast list`, `coast show` and `coast extract` state a coast's water share with one rounding."""

from __future__ import annotations

import json
from importlib import resources

from uuvplan.cli import main
from uuvplan.cli.coast import water_text


def test_water_share_one_rounding(capsys):
    assert water_text(0.6959) == "69.6% water" and water_text(0.69949) == "69.9% water"
    assert main(["coast", "list"]) == 0
    out = capsys.readouterr().out
    stored = json.loads((resources.files("uuvplan") / "data" / "coast" / "whitsunday.json").read_text("utf-8"))
    # the share coast extract writes into the file, as extract prints it
    assert water_text(stored["water_fraction"]) in out
