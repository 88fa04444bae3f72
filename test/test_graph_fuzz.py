"""The bounded fuzz over DDS (issue 19 item 1; tools/fuzz.py, ``python -m tools.fuzz`` is the
long one): one graph per robot, every topic its nodes subscribe to fuzzed in sequence
against the same graph with bad messages made from the message definitions.

Asserted: no node crashes, no command beyond the URDF or vehicle limits, and no finding (the
robot moving more than 1 mm / 1 mrad, a node that stops acting on valid input, an
unthrottled log line) other than the ones listed in KNOWN, which name a defect in a node
another change owns (README "Fuzzing"): remove an entry when its node is fixed. A KNOWN entry
that no longer shows is not an error (the defect may need load to show).
"""

import re

import pytest

from tools.fuzz import BOUNDED, Fuzzer, Manipulator, Vehicle

# (topic, regular expression on the finding's text): found by the fuzz on 2026-12-17 in
# nodes this change does not own; each is in the report to the lead
KNOWN = {
    'manipulator': [
        # the plant applies any finite push: /external_wrench 1e300 N flings the arm
        ('/external_wrench', r'moved'),
        ('/external_wrench', r'could not put the robot back'),
    ],
    'vehicle': [
        # vehicle plant: 'ignored /plan for the lead vehicle' is logged on every message
        (None, r'vehicle_plant logged \d+ lines'),
    ],
}


def _unexplained(graph, findings):
    out = []
    for f in findings:
        text = f.line()
        if not any((topic is None or f.topic == topic) and re.search(pattern, text)
                   for topic, pattern in KNOWN[graph]):
            out.append(text)
    return out


@pytest.mark.parametrize('robot', [Vehicle, Manipulator], ids=['vehicle', 'manipulator'])
def test_bounded_fuzz_keeps_every_node_running_and_the_robot_safe(robot):
    lines = []
    fuzzer = Fuzzer(robot(), BOUNDED, log=lines.append)
    rows, findings, notes = fuzzer.run()
    report = '\n'.join(lines + notes)
    assert rows, report
    assert sum(r.inputs for r in rows.values()) > 500, report
    # every topic of the robot's table was fuzzed
    assert set(fuzzer.tried) == {s.topic for s in fuzzer.robot.specs}, report
    assert all(r.crashes == 0 for r in rows.values()), report
    assert all(r.unsafe == 0 for r in rows.values()), report
    assert _unexplained(robot.name, findings) == [], report
