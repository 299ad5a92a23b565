"""The tolerant fixture check: rounding-level differences pass, anything
else fails (run by scripts/test)."""

import copy

from fixture_io import differ

FIXTURE = {
    "name": "case",
    "cases": [{"steps": 42, "x_end": [0.99, 4.1e-06, -2.0]}, {"steps": 7, "x_end": [1.0, 0.0]}],
    "matrix": [[1.0, 2e-15], [3e-15, 4.0]],
}


def changed(path, value):
    """FIXTURE with the entry at `path` (keys and indices) set to `value`."""
    out = copy.deepcopy(FIXTURE)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


def test_equal_passes():
    assert differ(FIXTURE, changed(["name"], "case"), 1e-8, "") == []


def test_rounding_relative_to_the_array_passes():
    # 1e-10 on an entry of 4.1e-06 is 2e-5 of the entry but 5e-11 of the array's largest.
    assert differ(FIXTURE, changed(["cases", 0, "x_end", 1], 4.1e-06 + 1e-10), 1e-8, "") == []
    assert differ(FIXTURE, changed(["matrix", 0, 1], 2e-15 + 3e-14), 1e-8, "") == []


def test_real_differences_fail():
    assert differ(FIXTURE, changed(["cases", 0, "x_end", 2], -2.0 + 1e-6), 1e-8, "")
    assert differ(FIXTURE, changed(["cases", 0, "steps"], 43), 1e-8, "")
    assert differ(FIXTURE, changed(["name"], "other"), 1e-8, "")
    assert differ(FIXTURE, changed(["cases", 1, "x_end"], [1.0, 0.0, 0.0]), 1e-8, "")
    assert differ(FIXTURE, changed(["matrix"], [1.0, 2e-15, 3e-15, 4.0]), 1e-8, "")
    assert differ(FIXTURE, changed(["cases", 1, "x_end", 0], float("nan")), 1e-8, "")
    assert differ(FIXTURE, {k: v for k, v in FIXTURE.items() if k != "name"}, 1e-8, "")
