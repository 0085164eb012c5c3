"""path.png draws online-Bug2's m-lines at its start, hits and leaves only
(issue 8: every redrawn m-line covered the map in yellow)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from quadbug_mj.outputs import plots


def fake_result(modes, m_lines):
    return SimpleNamespace(extra={"planner_series": {"mode": modes, "m_line": np.asarray(m_lines, float)},
                                  "start": [0.0, 0.0, 5.0], "goal": [9.0, 0.0, 5.0]})


def test_only_the_m_lines_at_the_start_hits_and_leaves_are_drawn():
    goal = (9.0, 0.0)
    # online-Bug2: a new m-line from the vehicle every period
    positions = [(0.1 * k, 0.05 * k) for k in range(12)]
    modes = ["go_to_goal"] * 4 + ["follow_boundary"] * 5 + ["go_to_goal"] * 3
    lines = [(p, goal) for p in positions]
    drawn = plots._m_lines(fake_result(modes, lines))
    # row 0 (start), row 4 (the hit), row 9 (the leave): three, not twelve
    want = [lines[0], lines[4], lines[9]]
    assert len(drawn) == 3
    for got, exp in zip(drawn, want):
        np.testing.assert_array_equal(got, np.asarray(exp))


def test_bug2s_fixed_m_line_is_drawn_once():
    line = ((0.0, 0.0), (9.0, 0.0))
    modes = ["go_to_goal"] * 3 + ["follow_boundary"] * 3 + ["go_to_goal"] * 2
    drawn = plots._m_lines(fake_result(modes, [line] * len(modes)))
    assert len(drawn) == 1
    np.testing.assert_array_equal(drawn[0], np.asarray(line))
