"""``index.html`` of a recorded run: the summary table and the PNG plots its topics allow.

:func:`write_report` reads the bag once (:func:`series.load_bag`), then per plot computes its
series and draws it; a plot whose topics the bag lacks becomes one line saying which, and the
other plots still appear. A section (manipulator, vehicle) whose topics are all absent is one
line too. Timing is always there.
"""

import html
import math
from dataclasses import dataclass, field
from pathlib import Path

from robolab_ros.report import figures as F
from robolab_ros.report import series as S
from robolab_ros.ros import topics as T

MANIPULATOR_TOPICS = (T.JOINT_STATES, T.JOINT_TRAJECTORY, T.ENDPOINT_POSE, T.FORCE_TORQUE,
                      T.ENDPOINT_WRENCH, *T.COMMAND_TOPICS.values())
VEHICLE_TOPICS = (T.ODOM, T.PLAN, T.ROUTE, T.LATERAL_DIAGNOSTICS, T.LATERAL_MODE,
                  T.BICYCLE_REFERENCE)


@dataclass
class Plot:
    """One entry of a section: a written PNG, or the line saying why there is none."""

    title: str
    png: str = ''
    missing: str = ''


@dataclass
class Section:
    title: str
    plots: list = field(default_factory=list)
    missing: str = ''


@dataclass
class Report:
    """What was written: the index, the sections, the metrics."""

    index: Path
    bag: S.BagData
    sections: list
    metrics: list

    @property
    def pngs(self):
        return [p.png for s in self.sections for p in s.plots if p.png]

    @property
    def missing_lines(self):
        return [f'{s.title}: {s.missing}' for s in self.sections if s.missing] + \
               [f'{p.title}: {p.missing}' for s in self.sections for p in s.plots if p.missing]


def _plot(out, name, title, series_fn, draw_fn, *args):
    """Compute the series, draw it, write ``name``.png; or a Plot saying what is missing."""
    from robolab_ros.plotting.figure import save_png

    try:
        data = series_fn()
    except S.MissingData as exc:
        return Plot(title, missing=str(exc))
    fig = draw_fn(data, *args)
    save_png(fig, out / f'{name}.png', dpi=90)
    return Plot(title, png=f'{name}.png')


def _section(bag, title, topics):
    present = [t for t in topics if bag.has(t)]
    if present:
        return Section(title), True
    return Section(title, missing=f'the bag has none of {", ".join(topics)}'), False


def build_sections(bag, out):
    out = Path(out)
    t0 = bag.start
    sections = []
    sec, show = _section(bag, 'manipulator', MANIPULATOR_TOPICS)
    if show:
        sec.plots += [
            _plot(out, 'joints', 'joint positions vs reference, error per joint',
                  lambda: S.joint_tracking(bag), F.joints_figure, t0),
            _plot(out, 'endpoint', 'endpoint path and position / orientation error',
                  lambda: S.endpoint_tracking(bag), F.endpoint_figure, t0),
            _plot(out, 'force', 'force vs reference', lambda: S.force_tracking(bag),
                  F.force_figure, t0),
            _plot(out, 'commands', 'commands and efforts', lambda: S.commands_and_efforts(bag),
                  F.commands_figure, t0)]
    sections.append(sec)
    sec, show = _section(bag, 'vehicle', VEHICLE_TOPICS)
    if show:
        sec.plots += [
            _plot(out, 'path', 'path driven vs /plan and /route', lambda: S.vehicle_path(bag),
                  F.vehicle_path_figure),
            _plot(out, 'lateral', 'lateral and heading error vs arc length, steering, speed',
                  lambda: S.lateral_diagnostics(bag), F.lateral_figure),
            _plot(out, 'mode', "the controller's mode", lambda: S.controller_mode(bag),
                  F.mode_figure, t0)]
    sections.append(sec)
    timing = S.topic_timing(bag)
    sec = Section('timing')
    if timing:
        sec.plots += [_plot(out, 'rates', 'rate of each topic over time', lambda: timing,
                            F.rates_figure, t0),
                      _plot(out, 'intervals', 'inter-arrival histograms', lambda: timing,
                            F.intervals_figure)]
    else:
        sec.plots.append(Plot('rates', missing='no topic has 3 or more messages'))
    sec.plots.append(_plot(out, 'diagnostics', 'answered fraction and tick times (/diagnostics)',
                           lambda: S.node_diagnostics(bag), F.diagnostics_figure, t0))
    sections.append(sec)
    return sections


def _fmt(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return '—'
    return f'{v:.4g}'


def render_html(bag, sections, metrics, title=None):
    e = html.escape
    title = title or f'robolab report: {bag.path}'
    n_msgs = sum(v.size for v in bag.times.values())
    ends = [v[-1] for v in bag.times.values() if v.size]
    dur = (max(ends) - bag.start) if ends else 0.0
    lines = ['<!DOCTYPE html>', '<html><head><meta charset="utf-8">',
             f'<title>{e(title)}</title>',
             '<style>body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}'
             'table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 8px;'
             'text-align:left}img{max-width:100%}.missing{color:#a40}</style>',
             '</head><body>', f'<h1>{e(title)}</h1>',
             f'<p>{n_msgs} messages on {len(bag.types)} topics, {dur:.3f} s of bag time.</p>',
             '<h2>summary</h2>']
    if metrics:
        lines.append('<table><tr><th>group</th><th>metric</th><th>value</th><th>unit</th>'
                     '<th>note</th></tr>')
        for m in metrics:
            lines.append(f'<tr><td>{e(m.group)}</td><td>{e(m.name)}</td>'
                         f'<td>{_fmt(m.value)}</td><td>{e(m.unit)}</td>'
                         f'<td>{e(m.note)}</td></tr>')
        lines.append('</table>')
    else:
        lines.append('<p class="missing">no metrics: the bag has no tracking or lateral-control '
                     'topics</p>')
    for sec in sections:
        lines.append(f'<h2>{e(sec.title)}</h2>')
        if sec.missing:
            lines.append(f'<p class="missing">{e(sec.missing)}</p>')
        for p in sec.plots:
            if p.png:
                lines.append(f'<h3>{e(p.title)}</h3><img src="{e(p.png)}" alt="{e(p.title)}">')
            else:
                lines.append(f'<p class="missing">{e(p.title)}: {e(p.missing)}</p>')
    lines.append('</body></html>')
    return '\n'.join(lines) + '\n'


def write_report(bag, out_dir):
    """Write ``out_dir/index.html`` and its PNGs of ``bag`` (a path, or a
    :class:`series.BagData` read already); return the Report.

    Raises :class:`robolab_ros.bag.BagError` (one line) when ``bag`` is not a readable bag.
    """
    bag = bag if isinstance(bag, S.BagData) else S.load_bag(bag)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sections = build_sections(bag, out)
    metrics = S.summary_metrics(bag)
    index = out / 'index.html'
    index.write_text(render_html(bag, sections, metrics), 'utf8')
    return Report(index=index, bag=bag, sections=sections, metrics=metrics)
