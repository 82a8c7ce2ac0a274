"""The viewer keeps station labels inside the map (issue: station 6's label cut at the east edge).

The viewer's own ``labelInside`` (cut out of viewer.js) runs in node with a stub canvas
context: a label beside a marker at an edge is mirrored to the side that lies inside.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from importlib import resources

import pytest

NODE = shutil.which("node")


def _function(src: str, name: str) -> str:
    start = src.index(f"function {name}(")
    depth, i = 0, src.index("{", start)
    while True:
        depth += {"{": 1, "}": -1}.get(src[i], 0)
        if depth == 0:
            return src[start:i + 1]
        i += 1


@pytest.mark.skipif(NODE is None, reason="needs node")
def test_labels_beside_edge_markers_stay_inside():
    src = (resources.files("uuvplan") / "report" / "viewer.js").read_text("utf-8")
    assert re.search(r"labelInside\(String\(i \+ 1\)", src), "station labels go through labelInside"
    script = f"""
    const drawn = [];
    const ctx = {{ measureText: (t) => ({{ width: 7 * t.length }}), save() {{}}, restore() {{}},
                  fillText: (t, x, y) => drawn.push([t, x, y]) }};
    const [xmin, ymin, xmax, ymax] = [0, 0, 1000, 1000];
    const px = (x) => 50 + x * 0.5, py = (y) => 20 + (1000 - y) * 0.5;
    {_function(src, "labelInside")}
    labelInside("6", px(995), py(500), 6, -6);      // at the east edge
    labelInside("12", px(500), py(999), 6, -6);     // at the north edge
    labelInside("goal", px(500), py(2), 9, 14);     // at the south edge
    labelInside("3", px(500), py(500), 6, -6);      // inside: unchanged
    console.log(JSON.stringify(drawn));
    """
    out = subprocess.run([NODE, "-e", script], capture_output=True, text=True, check=True).stdout
    drawn = json.loads(out)
    left, right, top, bottom = 50, 550, 20, 520
    for text, x, y in drawn:
        assert left <= x and x + 7 * len(text) <= right, (text, x)
        assert top <= y - 11 and y <= bottom, (text, y)
    assert drawn[-1][1:] == [306, 264]
