"""Foxglove layouts of the graphs, built with foxglove-sdk's ``foxglove.layouts``.

``config/foxglove_manipulator.json`` and ``config/foxglove_vehicle.json`` are these layouts
written out (``python -m robolab_ros.view.layouts`` rewrites them; a test checks the shipped
files are current). Import one in Foxglove (Layouts -> Import from file) while connected to
``robolab view``.

- manipulator: the 3D panel (the iiwa from ``/robot_description`` on ``/tf``, the measured
  and reference endpoint poses), joint positions, velocities and efforts, the endpoint's
  position against its reference, the wrist force against its reference, the diagnostics and
  the log;
- vehicle: the 3D panel following ``base_link`` over ``/plan`` and ``/route``, the x-y path
  driven (``/odom``) against ``/plan``, the lateral controller's lateral and heading errors,
  steering, commanded and measured speed, its mode over time, the diagnostics and the log.
"""

import argparse
import os

import foxglove.layouts as fl

from robolab_ros.robots import IIWA_BASE_FRAME, IIWA_JOINTS
from robolab_ros.ros import topics
from robolab_ros.vehicle.lateral_loop import DIAGNOSTICS_LAYOUT

TF_TOPIC = '/tf'
ROBOT_DESCRIPTION_TOPIC = '/robot_description'
GRAPHS = ('manipulator', 'vehicle')


def _plot(title, series, y_label=None, x_path=None):
    """A Plot panel of ``series`` [(FoxQL path, label)], against time unless ``x_path``."""
    paths = [fl.PlotSeries(value=value, label=label, timestamp_method='receiveTime')
             for value, label in series]
    config = fl.PlotConfig(paths=paths, show_legend=True, legend_display='top',
                           y_axis_label=y_label)
    if x_path is not None:
        for p in paths:
            p.timestamp_method = None
        config.x_axis_val = 'custom'
        config.x_axis_path = fl.PlotXAxisPath(value=x_path, enabled=True)
    return fl.PlotPanel(title=title, config=config)


def _side(panels):
    """Diagnostics and the log, under the plots."""
    return fl.TabContainer(tabs=[
        fl.TabItem(title='diagnostics', content=fl.DiagnosticsSummaryPanel(
            config=fl.DiagnosticsSummaryConfig(topic_to_render=topics.DIAGNOSTICS,
                                               sort_by_level=True))),
        fl.TabItem(title='log', content=fl.LogPanel(
            config=fl.LogConfig(topic_to_render='/rosout'))),
    ] + panels)


def _xyz(topic, field, label):
    return [(f'{topic}.{field}.{axis}', f'{label} {axis}') for axis in 'xyz']


def manipulator_layout():
    """The manipulator graph's layout (a ``foxglove.layouts.Layout``)."""
    three_d = fl.ThreeDeePanel(title='iiwa', config=fl.ThreeDeeConfig(
        follow_tf=IIWA_BASE_FRAME, fixed_frame=IIWA_BASE_FRAME, follow_mode='follow-pose',
        camera_state=fl.ThreeDeeCameraState(distance=2.5, phi=60, theta_offset=45,
                                            target_offset=(0.0, 0.0, 0.5)),
        scene=fl.BaseRendererSceneSettings(mesh_up_axis='z_up'),
        layers={
            'grid': fl.BaseRendererGridLayerSettings(frame_id=IIWA_BASE_FRAME, size=2,
                                                     divisions=20),
            'iiwa': fl.BaseRendererUrdfLayerSettings(
                label='iiwa', source_type='topic', topic=ROBOT_DESCRIPTION_TOPIC,
                control_mode='transforms', display_mode='visual'),
        },
        topics={
            topics.ENDPOINT_POSE: fl.BaseRendererPoseTopicSettings(
                visible=True, type='axis', axis_scale=0.15),
            topics.ENDPOINT_REFERENCE: fl.BaseRendererPoseTopicSettings(
                visible=True, type='arrow', color='#ff8c00'),
            topics.PLANNER_CARTESIAN_PATH: fl.BaseRendererPosesTopicSettings(
                visible=True, type='line', line_width=0.005),
        }))
    js = topics.JOINT_STATES
    joints = list(enumerate(IIWA_JOINTS))
    plots = fl.TabContainer(tabs=[
        fl.TabItem(title='joint positions', content=_plot(
            'joint positions (rad)', [(f'{js}.position[{i}]', n) for i, n in joints], 'rad')),
        fl.TabItem(title='joint velocities', content=_plot(
            'joint velocities (rad/s)', [(f'{js}.velocity[{i}]', n) for i, n in joints],
            'rad/s')),
        fl.TabItem(title='joint efforts', content=_plot(
            'joint efforts (N m)', [(f'{js}.effort[{i}]', n) for i, n in joints], 'N m')),
        fl.TabItem(title='endpoint', content=_plot(
            'endpoint position against its reference (m)',
            _xyz(topics.ENDPOINT_POSE, 'pose.position', 'measured')
            + _xyz(topics.ENDPOINT_REFERENCE, 'pose.position', 'reference'), 'm')),
        fl.TabItem(title='force', content=_plot(
            'wrist force against its reference (N)',
            _xyz(topics.FORCE_TORQUE, 'wrench.force', 'sensor')
            + _xyz(topics.WRENCH_REFERENCE, 'wrench.force', 'reference'), 'N')),
    ])
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=3, content=three_d),
        fl.SplitItem(proportion=2, content=fl.SplitContainer(direction='column', items=[
            fl.SplitItem(proportion=2, content=plots),
            fl.SplitItem(proportion=1, content=_side([])),
        ])),
    ]))


def vehicle_layout():
    """The vehicle graph's layout (a ``foxglove.layouts.Layout``)."""
    three_d = fl.ThreeDeePanel(title='vehicle', config=fl.ThreeDeeConfig(
        follow_tf='base_link', fixed_frame='odom', follow_mode='follow-position',
        camera_state=fl.ThreeDeeCameraState(distance=6, phi=50, theta_offset=0),
        layers={'grid': fl.BaseRendererGridLayerSettings(frame_id='odom', size=20,
                                                         divisions=20)},
        topics={
            topics.PLAN: fl.BaseRendererPosesTopicSettings(visible=True, type='line',
                                                           line_width=0.03),
            topics.ROUTE: fl.BaseRendererPosesTopicSettings(visible=True, type='arrow'),
            topics.ODOM: fl.BaseRendererPoseTopicSettings(visible=True, type='arrow',
                                                          color='#00c0ff'),
        }))
    diag = topics.LATERAL_DIAGNOSTICS
    col = {name: f'{diag}.data[{i}]' for i, name in enumerate(DIAGNOSTICS_LAYOUT)}
    odom = f'{topics.ODOM}.pose.pose.position'
    plots = fl.TabContainer(tabs=[
        fl.TabItem(title='path', content=_plot(
            'x-y path driven (/odom) against /plan (m)',
            [(f'{odom}.y', 'driven'), (f'{topics.PLAN}.poses[:].pose.position.y', 'plan')],
            'y (m)', x_path=f'{odom}.x')),
        fl.TabItem(title='errors', content=_plot(
            'lateral error (m) and heading error (rad)',
            [(col['y_e'], 'y_e (m)'), (col['psi_e'], 'psi_e (rad)'),
             (col['y_e_front'], 'y_e front axle (m)')])),
        fl.TabItem(title='steering', content=_plot(
            'steering (rad)', [(col['delta'], 'delta'), (col['saturated'], 'saturated')])),
        fl.TabItem(title='speed', content=_plot(
            'speed (m/s)', [(col['speed_cmd'], 'commanded'), (col['u'], 'measured')], 'm/s')),
    ])
    mode = fl.StateTransitionsPanel(title='controller mode', config=fl.StateTransitionsConfig(
        paths=[fl.StateTransitionsSeries(value=f'{topics.LATERAL_MODE}.data', label='mode')]))
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=3, content=three_d),
        fl.SplitItem(proportion=2, content=fl.SplitContainer(direction='column', items=[
            fl.SplitItem(proportion=2, content=plots),
            fl.SplitItem(proportion=1, content=mode),
            fl.SplitItem(proportion=1, content=_side([])),
        ])),
    ]))


LAYOUTS = {'manipulator': manipulator_layout, 'vehicle': vehicle_layout}


def layout_json(graph):
    """The layout of ``graph`` as the JSON text shipped in ``config/foxglove_GRAPH.json``."""
    import json

    return json.dumps(json.loads(LAYOUTS[graph]().to_json()), indent=2) + '\n'


def main(argv=None):
    """Write ``config/foxglove_GRAPH.json`` for every graph (or into ``--out DIR``)."""
    from robolab_ros.launch.graph import config_dir

    p = argparse.ArgumentParser(prog='python -m robolab_ros.view.layouts')
    p.add_argument('--out', default=None, help='directory (default the config/ directory)')
    args = p.parse_args(argv)
    out = args.out or config_dir()
    for graph in LAYOUTS:
        path = os.path.join(out, f'foxglove_{graph}.json')
        with open(path, 'w') as f:
            f.write(layout_json(graph))
        print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
