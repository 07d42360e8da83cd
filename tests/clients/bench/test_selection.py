"""measure_selection: one summary per candidate count, every timed selection counted."""

from __future__ import annotations

import math

import pytest

from clients.bench.selection import measure_line_of_sight, measure_selection


@pytest.mark.parametrize("line_of_sight", [False, True])
def test_one_finite_summary_per_size(line_of_sight: bool) -> None:
    out = measure_selection([6, 40], runs=4, line_of_sight=line_of_sight)
    assert list(out) == ["6", "40"]
    for s in out.values():
        assert s["n"] == 4 and math.isfinite(s["p50"]) and s["p95"] >= s["p50"]  # type: ignore[operator]


def test_line_of_sight_cost_is_measured_on_a_rendered_depth() -> None:
    out = measure_line_of_sight(runs=3)
    assert out["n"] == 3 and math.isfinite(out["p50"]) and out["p95"] >= out["p50"]  # type: ignore[operator]
