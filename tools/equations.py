"""Where the notes' numbered equations are implemented and tested: README's coverage table.

Usage (from the repository root)::

    .venv/bin/python tools/equations.py           # rewrite README's table
    .venv/bin/python tools/equations.py --check   # exit 1 if README is stale or coverage fell
    .venv/bin/python tools/equations.py --notes NOTES.txt   # re-read the equation list

The notes' equations are the labels ``\\tag{N.M}`` and ``(N.M)`` of the course notes; their
numbers and formulas are kept in ``tools/equations.yaml`` (``equations``), with the reasons
why some are deliberately left out (``left_out``) and the coverage figures the code may not
fall below (``floor``).

A **citation** is ``(N.M)``, or a range ``(N.M)-(N.K)`` / ``(N.M)–(N.K)`` (every equation
between), in a docstring or comment of ``robolab_ros/`` or ``sim_nodes/`` (doctest lines
aside); it belongs to the innermost function or class around it (the module for module-level
text). A **test** of a citing function is a test function of ``test/`` that refers to it by
name (a module-level function it can import, a method of a class the test module or
``conftest.py`` imports; a private function counts as tested through the public functions of
its module that call it), or one whose docstring or comments cite the equation. Sections are
written ``§3.4`` and are not citations.
"""

import argparse
import ast
import io
import os
import re
import sys
import tokenize
from collections import defaultdict

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, 'tools', 'equations.yaml')
README = os.path.join(ROOT, 'README.md')
CODE_DIRS = ('robolab_ros', 'sim_nodes')
TEST_DIR = 'test'
BEGIN, END = '<!-- equations:begin -->', '<!-- equations:end -->'
SHOWN = 3                 # functions and tests listed per equation; the rest are counted

_NUM = r'\(\s*(\d+)\.(\d+)\s*\)'
CITATION = re.compile(_NUM + r'(?:\s*(?:-|–|—|--|to)\s*' + _NUM + r')?')
LABEL = re.compile(r'\\tag\{(\d+)\.(\d+)\}|\((\d+)\.(\d+)\)')


def key(num):
    """Sort key of an equation number 'N.M'."""
    a, b = num.split('.')
    return int(a), int(b)


# ------------------------------------------------------------------------------------------
# the notes
# ------------------------------------------------------------------------------------------

def read_notes(path):
    """{'N.M': formula} of every numbered equation of the notes, in order of first label.

    The formula is the display math on the label's line, or on the line before when the
    label stands alone (a multi-line display), without ``$$`` and the label; at most 70
    characters."""
    lines = open(path, encoding='utf-8').read().splitlines()
    out = {}
    for i, line in enumerate(lines):
        for m in LABEL.finditer(line):
            num = '.'.join(g for g in m.groups() if g is not None)
            if num in out:
                continue
            text = LABEL.sub('', line).replace('$$', '').strip()
            j = i
            while not text and j > 0:
                j -= 1
                text = lines[j].replace('$$', '').strip()
            text = ' '.join(text.split())
            out[num] = text if len(text) <= 70 else text[:67] + '...'
    return dict(sorted(out.items(), key=lambda kv: key(kv[0])))


# ------------------------------------------------------------------------------------------
# the code: citations and the function they sit in
# ------------------------------------------------------------------------------------------

def cited_numbers(text, known):
    """The equation numbers ``text`` cites (ranges expanded), those in ``known`` only."""
    found = []
    for m in CITATION.finditer(text):
        a, b, c, d = m.groups()
        if c is not None and a == c and int(b) <= int(d):
            nums = [f'{a}.{k}' for k in range(int(b), int(d) + 1)]
        else:
            nums = [f'{a}.{b}'] + ([f'{c}.{d}'] if c is not None else [])
        found += [n for n in nums if n in known]
    return found


class Scope:
    """A module, class or function of the code, with its line range."""

    def __init__(self, module, path, qualname, kind, node, parent):
        self.module, self.path, self.qualname, self.kind = module, path, qualname, kind
        self.node, self.parent = node, parent
        self.start = node.lineno if hasattr(node, 'lineno') else 1
        self.end = getattr(node, 'end_lineno', None) or 10 ** 9
        self.name = qualname.rsplit('.', 1)[-1] if qualname else ''
        self.cls = parent.name if parent is not None and parent.kind == 'class' else None

    @property
    def label(self):
        path = self.path.removeprefix('robolab_ros/')
        return path + (f' `{self.qualname}`' if self.qualname else ' (module)')


def _scopes(module, path, tree):
    root = Scope(module, path, '', 'module', tree, None)
    out = [root]

    def walk(node, parent, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                kind = 'class' if isinstance(child, ast.ClassDef) else 'function'
                s = Scope(module, path, prefix + child.name, kind, child, parent)
                out.append(s)
                walk(child, s, prefix + child.name + '.')
            else:
                walk(child, parent, prefix)
    walk(tree, root, '')
    return out


def _innermost(scopes, line):
    best = scopes[0]
    for s in scopes[1:]:
        if s.start <= line <= s.end and s.start >= best.start:
            best = s
    return best


def _docstring_lines(node):
    """(line, text) of a docstring's lines, doctest input lines left out."""
    body = getattr(node, 'body', None)
    if not body or not isinstance(body[0], ast.Expr) or \
            not isinstance(getattr(body[0], 'value', None), ast.Constant) or \
            not isinstance(body[0].value.value, str):
        return []
    first = body[0].value.lineno
    out = []
    for k, text in enumerate(body[0].value.value.splitlines()):
        if text.strip().startswith(('>>>', '... ')) or text.strip() == '...':
            continue
        out.append((first + k, text))
    return out


def _comments(source):
    try:
        return [(tok.start[0], tok.string) for tok in
                tokenize.generate_tokens(io.StringIO(source).readline)
                if tok.type == tokenize.COMMENT]
    except (tokenize.TokenError, SyntaxError):
        return []


def _python_files(top):
    for base, dirs, files in os.walk(os.path.join(ROOT, top)):
        dirs[:] = sorted(d for d in dirs if not d.startswith(('.', '__')))
        for f in sorted(files):
            if f.endswith('.py'):
                yield os.path.join(base, f)


def _module_name(path):
    rel = os.path.relpath(path, ROOT)[:-3]
    return rel.replace(os.sep, '.').removesuffix('.__init__')


def scan_code(known):
    """{number: {Scope}} of the code's citations, and every module's scopes and calls."""
    cites = defaultdict(set)
    modules = {}
    for top in CODE_DIRS:
        for path in _python_files(top):
            source = open(path, encoding='utf-8').read()
            try:
                tree = ast.parse(source)
            except SyntaxError:
                continue
            module = _module_name(path)
            scopes = _scopes(module, os.path.relpath(path, ROOT).replace(os.sep, '/'), tree)
            modules[module] = scopes
            for s in scopes:
                for _, text in _docstring_lines(s.node):
                    for n in cited_numbers(text, known):
                        cites[n].add(s)
            for line, text in _comments(source):
                for n in cited_numbers(text, known):
                    cites[n].add(_innermost(scopes, line))
    return cites, modules


def _names(node):
    """Every identifier a node refers to: names and attribute names."""
    out = set()
    for n in ast.walk(node):
        if isinstance(n, ast.Name):
            out.add(n.id)
        elif isinstance(n, ast.Attribute):
            out.add(n.attr)
    return out


def public_reachers(modules):
    """{Scope: other public Scopes of its module that reach it}: how code that the tests do
    not name gets tested.

    A function reaches what its body names (``_helper(...)``, ``self._law(...)``,
    ``config.C1(...)``), and what those reach in turn; a method is also reached by its
    class."""
    out = {}
    for scopes in modules.values():
        funcs = [s for s in scopes if s.kind != 'module']
        by_name = defaultdict(list)
        for s in funcs:
            by_name[s.name].append(s)
        calls = {s: {t for n in _names(s.node) for t in by_name.get(n, ()) if t is not s}
                 for s in funcs}
        for p in funcs:
            if _private(p):
                continue
            seen, todo = set(), [p]
            while todo:
                x = todo.pop()
                for y in calls[x]:
                    if y not in seen:
                        seen.add(y)
                        todo.append(y)
            seen |= {s for s in funcs if s.parent is p}
            for s in seen - {p}:
                out.setdefault(s, set()).add(p)
    return out


def _private(scope):
    """A scope a test cannot name: a private name, or inside one."""
    s = scope
    while s is not None and s.kind != 'module':
        if s.name.startswith('_') and not (s.name.startswith('__') and s.name.endswith('__')):
            return True
        s = s.parent
    return False


# ------------------------------------------------------------------------------------------
# the tests
# ------------------------------------------------------------------------------------------

class TestFunction:
    def __init__(self, file, name, names, cites):
        self.file, self.name, self.names, self.cites = file, name, names, cites

    @property
    def label(self):
        return f'{self.file}::{self.name}'


def _imports(tree):
    """Dotted module paths a test module imports (``from X import Y`` gives X and X.Y)."""
    out = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            out |= {a.name for a in n.names}
        elif isinstance(n, ast.ImportFrom) and n.module:
            if n.module not in ('robolab_ros', 'sim_nodes'):
                out.add(n.module)
            out |= {f'{n.module}.{a.name}' for a in n.names}
    return out


def scan_tests(known):
    """The test functions (with what they name and cite), and per test file the modules
    it sees (its imports and conftest's) and the names it mentions."""
    tests, seen, mentioned = [], {}, {}
    conftest_imports, conftest_names = set(), set()
    conf = os.path.join(ROOT, TEST_DIR, 'conftest.py')
    if os.path.exists(conf):
        ctree = ast.parse(open(conf, encoding='utf-8').read())
        conftest_imports, conftest_names = _imports(ctree), _names(ctree)
    for path in _python_files(TEST_DIR):
        base = os.path.basename(path)
        if not base.startswith('test_'):
            continue
        source = open(path, encoding='utf-8').read()
        try:
            tree = ast.parse(source)
        except SyntaxError:            # pytest reports it; the table counts what parses
            continue
        rel = os.path.relpath(path, ROOT).replace(os.sep, '/')
        seen[rel] = _imports(tree) | conftest_imports
        mentioned[rel] = _names(tree) | conftest_names
        helpers = {n.name: n for n in tree.body
                   if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
                   and not n.name.startswith('test_')}
        comments = _comments(source)
        for node, prefix in _test_nodes(tree):
            names, todo, done = set(), [node], set()
            while todo:                      # the test, and the helpers/fixtures it uses
                x = todo.pop()
                new = _names(x) | {a.arg for a in getattr(x, 'args', ast.arguments(
                    posonlyargs=[], args=[], kwonlyargs=[], kw_defaults=[], defaults=[])).args}
                names |= new
                for h in new & set(helpers) - done:
                    done.add(h)
                    todo.append(helpers[h])
            text = ' '.join(t for _, t in _docstring_lines(node))
            text += ' '.join(t for line, t in comments if node.lineno <= line <= node.end_lineno)
            tests.append(TestFunction(rel, prefix + node.name, names,
                                      set(cited_numbers(text, known))))
    return tests, seen, mentioned


def _test_nodes(tree):
    for n in tree.body:
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.name.startswith('test'):
            yield n, ''
        elif isinstance(n, ast.ClassDef) and n.name.startswith('Test'):
            for m in n.body:
                if isinstance(m, (ast.FunctionDef, ast.AsyncFunctionDef)) and \
                        m.name.startswith('test'):
                    yield m, n.name + '::'


_SEES = {}


def _sees(file, imports, module):
    """Whether a test file that imports ``imports`` can reach ``module`` (memoised)."""
    k = (file, module)
    if k not in _SEES:
        _SEES[k] = any(module == m or module.startswith(m + '.') or m.startswith(module + '.')
                       for m in imports)
    return _SEES[k]


def tests_of(scope, tests, seen, mentioned, reachers):
    """The tests that exercise ``scope`` (see the module docstring)."""
    if scope.kind == 'module':
        return set()
    out = set()
    for p in reachers.get(scope, ()):
        out |= _direct_tests(p, tests, seen, mentioned)
    if not _private(scope):
        out |= _direct_tests(scope, tests, seen, mentioned)
    return out


def _direct_tests(scope, tests, seen, mentioned):
    """The tests that name ``scope`` (public) themselves."""
    out = set()
    dunder = scope.name.startswith('__')
    for t in tests:
        if not _sees(t.file, seen[t.file], scope.module):
            continue
        if scope.cls is None:                  # a module-level function or class
            if scope.name in t.names:
                out.add(t)
        elif scope.cls in mentioned[t.file] and (
                (dunder and scope.cls in t.names) or (not dunder and scope.name in t.names)):
            out.add(t)
    return out


# ------------------------------------------------------------------------------------------
# the table
# ------------------------------------------------------------------------------------------

def coverage(data):
    """Rows and figures: {number: (scopes, tests)}, cited count, tested count, total."""
    known = data['equations']
    cites, modules = scan_code(known)
    tests, seen, mentioned = scan_tests(known)
    reachers = public_reachers(modules)
    rows = {}
    for num in known:
        scopes = sorted(cites.get(num, ()),        # functions first, module overviews last
                        key=lambda s: (s.kind == 'module', s.module, s.qualname))
        rank = {}            # 0: cites the equation, 1: names the function, 2: reaches it
        for s in scopes:
            for t in tests_of(s, tests, seen, mentioned, reachers):
                rank[t] = min(rank.get(t, 2), 2)
            if s.kind != 'module' and not _private(s):
                for t in _direct_tests(s, tests, seen, mentioned):
                    rank[t] = 1
        for t in tests:
            if num in t.cites:
                rank[t] = 0
        rows[num] = (scopes, sorted(rank, key=lambda t: (rank[t], t.label)))
    cited = sum(1 for s, _ in rows.values() if s)
    tested = sum(1 for s, t in rows.values() if s and t)
    return rows, cited, tested, len(known)


def _cell(items, fmt):
    shown = [fmt(x) for x in items[:SHOWN]]
    if len(items) > SHOWN:
        shown.append(f'+{len(items) - SHOWN} more')
    return '<br>'.join(shown) if shown else '—'


def render(data, rows, cited, tested, total):
    left = data.get('left_out') or {}
    lines = [
        BEGIN,
        '<!-- generated by tools/equations.py from the code; edit tools/equations.yaml for '
        'the reasons, then run the script -->',
        '',
        f'Cited in the code: **{cited} of {total}** ({100 * cited / total:.1f} %); cited and '
        f'under a test: **{tested} of {total}** ({100 * tested / total:.1f} %).',
        '',
        '| eq. | in the notes | implemented in | tested by |',
        '| --- | --- | --- | --- |',
    ]
    for num, (scopes, tests) in rows.items():
        formula = data['equations'][num].replace('|', '\\|').replace('`', "'")
        impl = _cell(scopes, lambda s: s.label) if scopes else \
            ('left out, see below' if num in left else '—')
        lines.append(f'| ({num}) | `{formula}` | {impl} | '
                     f'{_cell(tests, lambda t: "`" + t.label + "`")} |')
    out = [n for n, (s, _) in rows.items() if not s]
    lines += ['', f'Deliberately left out ({len(out)}), and why:', '']
    for num in out:
        lines.append(f'- ({num}): {left.get(num, "no reason recorded yet")}')
    lines.append(END)
    return '\n'.join(lines)


def _replace_block(text, block):
    if BEGIN not in text or END not in text:
        raise SystemExit(f'README.md has no {BEGIN} ... {END} block')
    a = text.index(BEGIN)
    b = text.index(END) + len(END)
    return text[:a] + block + text[b:]


def problems(data, rows, cited, tested, total, readme_text, block):
    """What --check fails on, as messages."""
    out = []
    floor = data.get('floor') or {}
    if cited < floor.get('cited', 0):
        out.append(f'cited equations fell to {cited} of {total}; the floor is {floor["cited"]}')
    if tested < floor.get('tested', 0):
        out.append(f'cited and tested equations fell to {tested} of {total}; the floor is '
                   f'{floor["tested"]}')
    left = data.get('left_out') or {}
    for num in left:
        if num not in rows:
            out.append(f'left_out lists ({num}), which the notes do not number')
        elif rows[num][0]:
            out.append(f'({num}) is cited now (by {rows[num][0][0].label}); remove it from '
                       f'left_out in tools/equations.yaml')
    for num, (scopes, _) in rows.items():
        if not scopes and num not in left:
            out.append(f'({num}) is neither cited nor in left_out with a reason')
    if _stable(_replace_block(readme_text, block)) != _stable(readme_text):
        out.append('README.md\'s equation table is stale: run .venv/bin/python '
                   'tools/equations.py')
    return out


def _stable(text):
    """README's table without its 'tested by' column: the check holds the citations and
    the coverage figures to the code, while the names of the tests that reach a function
    (which any new or renamed test changes) are refreshed whenever the script runs."""
    out = []
    for line in text.splitlines():
        if line.startswith('| (') and line.count(' | ') >= 3:
            line = line.rsplit(' | ', 1)[0]
        out.append(line)
    return '\n'.join(out)


DATA_HEADER = """\
# tools/equations.py: the notes' numbered equations and what README's coverage table needs.
# floor: the coverage the code may not fall below (test/test_equations.py checks it).
# left_out: equations no function implements, and why (quote the numbers: '2.10', not 2.10).
# equations: number -> formula, read from the notes by `tools/equations.py --notes NOTES`.
"""


def write_data(data):
    """tools/equations.yaml from ``data``: the header, floor, left_out, equations."""
    text = DATA_HEADER
    for part in ('floor', 'left_out', 'equations'):
        text += yaml.safe_dump({part: data.get(part) or {}}, allow_unicode=True,
                               sort_keys=False, width=99)
    with open(DATA, 'w', encoding='utf-8') as f:
        f.write(text)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--check', action='store_true',
                    help='change nothing; exit 1 if README is stale or coverage fell')
    ap.add_argument('--notes', help='re-read the equation list from the notes text')
    args = ap.parse_args(argv)
    data = yaml.safe_load(open(DATA, encoding='utf-8'))
    if args.notes:
        data['equations'] = read_notes(args.notes)
        write_data(data)
    for part in ('equations', 'left_out'):
        bad = [k for k in (data.get(part) or {}) if not isinstance(k, str)]
        if bad:       # an unquoted 2.10 reads as the float 2.1
            raise SystemExit(f'tools/equations.yaml: quote the equation numbers of {part}: '
                             f'{bad}')
    data['left_out'] = data.get('left_out') or {}
    rows, cited, tested, total = coverage(data)
    block = render(data, rows, cited, tested, total)
    text = open(README, encoding='utf-8').read()
    print(f'cited {cited}/{total} ({100 * cited / total:.1f} %), cited and tested '
          f'{tested}/{total} ({100 * tested / total:.1f} %)')
    if args.check:
        bad = problems(data, rows, cited, tested, total, text, block)
        for msg in bad:
            print(f'equations: {msg}', file=sys.stderr)
        return 1 if bad else 0
    new = _replace_block(text, block)
    if new != text:
        with open(README, 'w', encoding='utf-8') as f:
            f.write(new)
        print('README.md updated')
    return 0


if __name__ == '__main__':
    sys.exit(main())
