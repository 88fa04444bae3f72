"""``robolab check-driver`` over real DDS: it passes the three PyBullet plants, each started
alone on a domain of its own, passive and with ``--allow-motion``, and the drivers on the base
classes (the arm and car mocks, the template drivers of sim_nodes/); it fails exactly the
named check against stand-in drivers with one fault each (test/faulty_driver.py).

Every process runs on a reserved domain with localhost discovery and is stopped by its
process group.
"""

import json
import os
import subprocess
import sys
import time

import pytest

from robolab_ros.launch.harness import graph_env, start_process, stop_process
from robolab_ros.ros import check_driver as cd
from support import reserve_domain_id

HERE = os.path.dirname(os.path.abspath(__file__))
FAULTY = os.path.join(HERE, 'faulty_driver.py')
PLANTS = {'manipulator': 'sim_nodes.manipulator_plant', 'vehicle': 'sim_nodes.vehicle_plant',
          'diff_drive': 'sim_nodes.diff_drive_plant'}
# the checks each plant must PASS (not merely not fail); the rest may PASS or SKIP
MUST_PASS = {
    'manipulator': ['joint_states.present', 'joint_states.qos', 'joint_states.rate',
                    'joint_states.stamps', 'joint_states.clock', 'joint_states.names',
                    'joint_states.order', 'joint_states.arrays', 'joint_states.limits',
                    'joint_states.velocity', 'joint_states.efforts', 'clock.present',
                    'clock.qos', 'clock.rate', 'commands.present', 'commands.qos',
                    'wrench.present', 'wrench.clock', 'wrench.frame'],
    'vehicle': ['odom.present', 'odom.qos', 'odom.rate', 'odom.stamps', 'odom.clock',
                'odom.frames', 'odom.twist', 'vehicle_joint_states.names',
                'vehicle_joint_states.rate', 'vehicle_joint_states.velocity', 'clock.rate',
                'reference.present', 'reference.qos'],
    'diff_drive': ['odom.present', 'odom.qos', 'odom.rate', 'odom.stamps', 'odom.clock',
                   'odom.frames', 'odom.twist', 'vehicle_joint_states.names',
                   'vehicle_joint_states.rate', 'vehicle_joint_states.velocity', 'clock.rate',
                   'cmd_vel.present', 'cmd_vel.qos'],
}
ACTIVE = ['active.hold', 'active.nan', 'active.timeout']


def check_driver(graph, driver, *args, timeout=240):
    """Start ``driver`` (argv) alone on a fresh domain, run ``robolab check-driver GRAPH
    --json ARGS`` against it; (exit code, report, {name: result}, driver output)."""
    d = reserve_domain_id()
    env = graph_env(d)
    proc = start_process(driver, env)
    try:
        run = subprocess.run([sys.executable, '-m', 'robolab_ros.cli', 'check-driver', graph,
                              '--json', '--domain-id', str(d), '--wait', '60', *args],
                             env=env, capture_output=True, text=True, timeout=timeout)
    finally:
        code, out = stop_process(proc)
    assert code == 0, f'the driver did not stop cleanly ({code}):\n{out[-3000:]}'
    assert run.stdout.strip(), run.stderr[-3000:]
    report = json.loads(run.stdout)
    return run.returncode, report, {r['name']: r for r in report['results']}, out


def lines(results):
    return '\n'.join(f"{r['status']} {r['name']}: {r['figure']} -- {r['reason']}"
                     for r in results.values())


@pytest.mark.parametrize('graph', list(PLANTS))
def test_the_plants_keep_the_contract_with_motion(graph):
    code, report, results, out = check_driver(
        graph, ['python', '-m', PLANTS[graph]], '--duration', '3', '--allow-motion')
    assert code == 0 and report['passed'] and not report['failed'], lines(results)
    for name in MUST_PASS[graph] + ACTIVE:
        assert results[name]['status'] == 'PASS', lines(results)
    # the figures are measured: the contract's rate on the stamps, sim time on /clock
    state = 'joint_states' if graph == 'manipulator' else 'odom'
    nominal = 500.0 if graph == 'manipulator' else 100.0
    assert abs(results[f'{state}.rate']['value'] / nominal - 1) < 0.01
    assert 'sim time' in results[f'{state}.clock']['reason']
    if graph == 'manipulator':
        assert results['active.wrong_length']['status'] == 'PASS'
        # the plant saw the bad commands, dropped them and held after the timeout
        assert 'not matching the expected size (7)' in out and 'non-finite' in out
        assert 'holding position' in out
    else:
        assert results['active.wrong_length']['status'] == 'SKIP'
        assert 'brak' in out or 'stopping' in out


def test_the_arm_plant_on_the_velocity_interface_holds_and_stops():
    code, report, results, out = check_driver(
        'manipulator', ['python', '-m', PLANTS['manipulator'], '--ros-args', '-p',
                        'command_interface:=velocity'],
        '--duration', '2', '--allow-motion', '--interface', 'velocity')
    assert code == 0 and report['passed'], lines(results)
    assert results['commands.present']['figure'].startswith('/forward_velocity_controller')
    for name in ACTIVE + ['active.wrong_length', 'active.velocity']:
        assert results[name]['status'] == 'PASS', lines(results)
    # the last velocity stays for the 0.5 s timeout, then the plant holds
    rest = float(results['active.timeout']['figure'].split('at rest ')[1].split(' s')[0])
    assert 0.3 < rest < 0.6, results['active.timeout']


@pytest.mark.parametrize('driver, interface', [
    ('sim_nodes.mock_plant', 'position'), ('sim_nodes.mock_plant', 'velocity'),
    ('sim_nodes.example_driver', 'position')])
def test_the_drivers_on_the_base_class_keep_the_contract(driver, interface):
    """The mock plant (sim time, /clock) and the example driver for a made-up SDK (wall
    time, no /clock), both on robolab_ros.ros.driver.JointDriver."""
    code, report, results, out = check_driver(
        'manipulator', ['python', '-m', driver, '--ros-args', '-p',
                        f'command_interface:={interface}'],
        '--duration', '2', '--allow-motion', '--interface', interface)
    assert code == 0 and report['passed'], lines(results)
    for name in ACTIVE + ['active.wrong_length', 'joint_states.rate', 'joint_states.clock',
                         'joint_states.velocity']:
        assert results[name]['status'] == 'PASS', lines(results)


CAR_DRIVERS = [
    pytest.param('vehicle', ['python', '-m', 'sim_nodes.mock_plant', '--ros-args', '-r',
                             '__node:=vehicle_plant'], id='vehicle-mock'),
    pytest.param('vehicle', ['python', '-m', 'sim_nodes.example_vehicle_driver'],
                 id='vehicle-example-driver'),
    pytest.param('diff_drive', None, id='diff_drive-mock', marks=pytest.mark.skip(
        reason='no diff-drive mock yet (--plant mock refuses the diff_drive graph); '
               'check-driver diff_drive runs against the PyBullet husky above')),
]


@pytest.mark.parametrize('graph, driver', CAR_DRIVERS)
def test_the_car_mock_and_the_car_driver_on_the_base_class_keep_the_contract(graph, driver):
    """The vehicle mock (sim time, /clock, as the launcher starts it for --plant mock) and the
    stand-in for the racecar (a made-up car SDK, wall time, no /clock), both on
    robolab_ros.ros.driver.VehicleDriver."""
    code, report, results, out = check_driver(graph, driver, '--duration', '2',
                                              '--allow-motion')
    assert code == 0 and report['passed'], lines(results)
    for name in MUST_PASS[graph] + ACTIVE + ['active.twist', 'vehicle_joint_states.limits',
                                             'vehicle_joint_states.efforts']:
        if name == 'clock.rate' and 'mock' not in driver[2]:
            assert results['clock.present']['status'] == 'SKIP', lines(results)
            continue
        assert results[name]['status'] == 'PASS', lines(results)
    clock = 'sim time' if 'mock' in driver[2] else 'wall time'
    assert clock in results['odom.clock']['reason'], results['odom.clock']
    assert 'dropped reference: non-finite' in out and 'braking to a stop' in out, out
    # braked within the reference timeout (1.0 s) and the checker's allowances
    rest = float(results['active.timeout']['figure'].split('at rest ')[1].split(' s')[0])
    print(f"\n{driver[2]}: odom {results['odom.rate']['figure']}; at rest {rest:.3f} s after "
          'the last reference')
    assert rest < 1.0 + 0.01 + 0.3 + 0.05


def test_passive_check_commands_nothing():
    code, report, results, out = check_driver(
        'manipulator', ['python', '-m', PLANTS['manipulator']], '--duration', '3')
    assert code == 0 and report['passed'], lines(results)
    assert not [n for n in results if n.startswith('active.')]
    assert 'dropped command' not in out and 'holding position' not in out


@pytest.mark.parametrize('interface', ['position', 'velocity'])
def test_the_faulty_driver_without_a_fault_passes(interface):
    """The control for the faults below: the same stand-in, keeping the contract."""
    code, report, results, out = check_driver(
        'manipulator', ['python', FAULTY, '--fault', 'none', '--interface', interface],
        '--duration', '2', '--allow-motion', '--interface', interface)
    assert code == 0 and report['passed'], lines(results)
    assert results['wrench.present']['status'] == 'SKIP'      # optional: no F/T sensor
    for name in ACTIVE + ['active.wrong_length', 'joint_states.velocity', 'active.velocity']:
        assert results[name]['status'] == 'PASS', lines(results)


def test_a_driver_on_wall_time_without_clock_passes():
    """A real robot's driver: no /clock, stamps from the wall clock."""
    code, report, results, out = check_driver(
        'manipulator', ['python', FAULTY, '--clock', 'wall'], '--duration', '2')
    assert code == 0 and report['passed'], lines(results)
    assert results['clock.present']['status'] == 'SKIP'
    assert 'wall time' in results['joint_states.clock']['reason']
    assert abs(results['joint_states.clock']['value']) < 0.1      # s, stamp - arrival


FAULTS = [
    # (fault, driver options, checker options, the one check that must fail)
    ('wrong_order', [], [], 'joint_states.order'),
    ('rate_low', [], [], 'joint_states.rate'),
    ('wall_stamps', [], [], 'joint_states.clock'),
    ('best_effort', [], [], 'joint_states.qos'),
    ('nan_accepted', [], ['--allow-motion'], 'active.nan'),
    ('no_hold', ['--interface', 'velocity'], ['--allow-motion', '--interface', 'velocity'],
     'active.timeout'),
]


@pytest.mark.parametrize('fault, driver_opts, check_opts, expected', FAULTS,
                         ids=[f[0] for f in FAULTS])
def test_a_faulty_driver_fails_exactly_its_check(fault, driver_opts, check_opts, expected):
    code, report, results, out = check_driver(
        'manipulator', ['python', FAULTY, '--fault', fault, *driver_opts],
        '--duration', '2', *check_opts)
    assert code == 1, lines(results)
    assert report['failed'] == [expected], lines(results)
    if fault == 'rate_low':
        assert abs(results[expected]['value'] - 450.0) < 5.0
    if fault == 'wall_stamps':
        assert results[expected]['value'] > 1e9        # s between the stamps and /clock
    if fault == 'no_hold':
        assert 'never came to rest' in results[expected]['figure']


def test_nothing_on_the_domain_fails_presence_and_exits_1():
    d = reserve_domain_id()
    t0 = time.monotonic()
    run = subprocess.run([sys.executable, '-m', 'robolab_ros.cli', 'check-driver', 'vehicle',
                          '--domain-id', str(d), '--wait', '1', '--duration', '0.5'],
                         env=graph_env(d), capture_output=True, text=True, timeout=120)
    assert run.returncode == 1, run.stdout + run.stderr
    assert 'FAIL  odom.present' in run.stdout and 'FAIL  reference.present' in run.stdout
    assert 'SKIP  clock.present' in run.stdout      # optional: a wall-clock driver has none
    assert time.monotonic() - t0 < 60


def test_bad_command_lines_exit_2(capsys):
    assert cd.main(['boat']) == 2
    assert "invalid choice: 'boat'" in capsys.readouterr().err
    assert cd.main(['vehicle', '--interface', 'velocity']) == 2
    assert '--interface is for the manipulator' in capsys.readouterr().err
    assert cd.main(['manipulator', '--duration', '0']) == 2
    assert cd.main(['manipulator', '--config', '/no/such.yaml']) == 2
    assert 'does not exist' in capsys.readouterr().err
