"""README's table of the notes' equations (tools/equations.py): current, and coverage kept."""

import importlib.util
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, 'tools', 'equations.py')


def _tool():
    spec = importlib.util.spec_from_file_location('equations_tool', SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_readme_table_is_current_and_coverage_holds():
    r = subprocess.run([sys.executable, SCRIPT, '--check'], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_citations_ranges_and_sections():
    eq = _tool()
    known = {'3.8', '3.9', '3.10', '3.11', '4.15', '9.61', '9.62', '9.63'}
    text = ('(3.8)/(4.15), (3.9)-(3.11), (9.61)–(9.63); §3.4 is a section, (2.3.2) one '
            'too, (0.5) no equation')
    assert sorted(eq.cited_numbers(text, known), key=eq.key) == \
        ['3.8', '3.9', '3.10', '3.11', '4.15', '9.61', '9.62', '9.63']


def test_doctest_lines_are_not_citations():
    import ast
    eq = _tool()
    tree = ast.parse('def f():\n    """Cites (1.3).\n\n    >>> f(1.2)\n    """\n')
    lines = [t for _, t in eq._docstring_lines(tree.body[0])]
    assert eq.cited_numbers(' '.join(lines), {'1.2', '1.3'}) == ['1.3']


def test_staleness_is_about_the_citations_not_the_test_names():
    eq = _tool()
    row = '| (4.6) | `x` | manipulator/model.py `RobotModel.jacobian` | `test/a.py::t1` |'
    # a new or renamed test that reaches the function: not stale
    assert eq._stable(row) == eq._stable(row.replace('`test/a.py::t1` |',
                                                     '`test/a.py::t2`<br>+3 more |'))
    # another function cites the equation, or the coverage line moved: stale
    assert eq._stable(row) != eq._stable(row.replace('jacobian', 'endpoint_state'))
    assert eq._stable('**217 of 221**') != eq._stable('**216 of 221**')
