"""``config/foxglove_layout.json``: the Foxglove layout of a run, for a bag and for the live view.

    foxglove_layout [--check] [--output config/foxglove_layout.json]

Left, a 3D panel: the robot (its URDF from ``/robot_description``, moved by ``/tf``), the desired
and measured end-effector and the payload (``/viz/markers``), both paths of the hand
(``/viz/ee_path``), on a grid in ``world``. Right, the signals of the paper's figures: desired
vs measured X, Y, Z (Figs. 6-8), Kp and Ki of X and Z (Figs. 9-10), the torso's angular
momentum (the fuzzy input s-dot, eq. 15) and pitch, and the controller state
(``/fuzzy_pi/state``). Written in the layout format Foxglove exports and imports
(``configById`` + ``layout``); every plot uses the log time, which is sim time in a bag and live.

The file is generated from this module (``--check`` fails when it is stale, as the test does),
and ``tests/test_foxglove.py`` checks every topic and field it names against a recorded bag.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from fuzzypi_viz.scene import DESCRIPTION, MARKERS, PATH, PITCH

STATE = '/fuzzy_pi/state'
MOMENTUM = '/torso/angular_momentum'
AXES = {'x': 0, 'y': 1, 'z': 2}  # FuzzyPIState.axes order
DESIRED_COLOR = '#26bf40'  # the scene's marker colours
MEASURED_COLOR = '#2673ff'
THREE_D = '3D!robot'
STATE_PANEL = 'RawMessages!state'


def series(path: str, label: str, color: str | None = None) -> dict[str, Any]:
    out = {'value': path, 'enabled': True, 'timestampMethod': 'receiveTime', 'label': label}
    if color:
        out['color'] = color
    return out


def plot(title: str, paths: Iterable[dict[str, Any]]) -> dict[str, Any]:
    return {
        'foxglovePanelTitle': title,
        'paths': list(paths),
        'showXAxisLabels': True,
        'showYAxisLabels': True,
        'showLegend': True,
        'legendDisplay': 'floating',
        'showPlotValuesInLegend': False,
        'isSynced': True,
        'xAxisVal': 'timestamp',
        'sidebarDimension': 240,
    }


def plots() -> dict[str, dict[str, Any]]:
    """The plot panels by id: Figs. 6-10's signals and the torso's."""
    out = {}
    for axis, i in AXES.items():
        out[f'Plot!{axis}'] = plot(
            f'{axis.upper()} position (m): desired vs measured',
            [
                series(f'{STATE}.axes[{i}].desired', f'desired {axis}', DESIRED_COLOR),
                series(f'{STATE}.axes[{i}].measured', f'measured {axis}', MEASURED_COLOR),
            ],
        )
    for axis in ('x', 'z'):
        i = AXES[axis]
        out[f'Plot!gains_{axis}'] = plot(
            f'{axis.upper()} gains: Kp (1/s), Ki (1/s^2)',
            [
                series(f'{STATE}.axes[{i}].kp', f'Kp {axis}'),
                series(f'{STATE}.axes[{i}].ki', f'Ki {axis}'),
            ],
        )
    out['Plot!momentum'] = plot(
        'Torso angular momentum (N m s)',
        [
            series(f'{MOMENTUM}.vector.y', 'L_y (pitch, eq. 15)'),
            series(f'{STATE}.axes[0].momentum_change', 'momentum change (fuzzy s-dot)'),
        ],
    )
    out['Plot!pitch'] = plot('Torso pitch (rad)', [series(f'{PITCH.name}.data', 'pitch')])
    return out


def three_d(links: Iterable[str], world_frame: str, shown: Sequence[str]) -> dict[str, Any]:
    """The 3D panel: the robot, the markers, the paths; frame axes only for ``shown``."""
    return {
        'cameraState': {
            'perspective': True,
            'distance': 3.0,
            'phi': 65.0,
            'thetaOffset': 135.0,
            'targetOffset': [0.3, 0.0, 1.0],
            'target': [0.0, 0.0, 0.0],
            'targetOrientation': [0.0, 0.0, 0.0, 1.0],
            'fovy': 45.0,
            'near': 0.01,
            'far': 5000.0,
        },
        'followMode': 'follow-none',
        'followTf': world_frame,
        'scene': {'transforms': {'showLabel': False}},
        'transforms': {f'frame:{link}': {'visible': False} for link in sorted(links)}
        | {f'frame:{link}': {'visible': True} for link in shown},
        'topics': {MARKERS.name: {'visible': True}, PATH.name: {'visible': True}},
        'layers': {
            'grid': {
                'layerId': 'foxglove.Grid',
                'instanceId': 'grid',
                'label': 'Ground',
                'visible': True,
                'frameLocked': True,
                'frameId': world_frame,
                'size': 4,
                'divisions': 20,
                'lineWidth': 1,
                'color': '#248eff',
                'position': [0, 0, 0],
                'rotation': [0, 0, 0],
                'order': 1,
            },
            'robot': {
                'layerId': 'foxglove.Urdf',
                'instanceId': 'robot',
                'label': 'Robot',
                'visible': True,
                'frameLocked': True,
                'sourceType': 'topic',
                'topic': DESCRIPTION.name,
                'url': '',
                'filePath': '',
                'parameter': '',
                'framePrefix': '',
                'displayMode': 'visual',
                'fallbackColor': '#b4b4b4',
                'order': 2,
            },
        },
        'imageMode': {},
    }


def split(direction: str, items: Sequence[Any]) -> Any:
    """A mosaic (Foxglove's layout tree) of ``items`` side by side in equal parts."""
    if len(items) == 1:
        return items[0]
    return {
        'first': items[0],
        'second': split(direction, items[1:]),
        'direction': direction,
        'splitPercentage': 100.0 / len(items),
    }


def layout(links: Iterable[str], world_frame: str, ee_link: str, base_link: str) -> dict:
    """The whole layout for a robot with these links and frames."""
    config = {THREE_D: three_d(links, world_frame, (world_frame, base_link, ee_link))}
    config |= plots()
    config[STATE_PANEL] = {
        'foxglovePanelTitle': 'Controller state',
        'topicPath': STATE,
        'diffEnabled': False,
        'diffMethod': 'custom',
        'diffTopicPath': '',
        'showFullMessageForDiff': False,
    }
    right = split(
        'column',
        [
            split('row', ['Plot!x', 'Plot!y', 'Plot!z']),
            split('row', ['Plot!gains_x', 'Plot!gains_z']),
            split('row', ['Plot!momentum', 'Plot!pitch']),
            STATE_PANEL,
        ],
    )
    mosaic = {'first': THREE_D, 'second': right, 'direction': 'row', 'splitPercentage': 40.0}
    return {
        'configById': config,
        'globalVariables': {},
        'userNodes': {},
        'playbackConfig': {'speed': 1.0},
        'layout': mosaic,
    }


def text(document: dict) -> str:
    return json.dumps(document, indent=2) + '\n'


def project_layout(root: Path) -> dict:
    """The layout of the project's robot (``config/robot.yaml``, its URDF)."""
    import yaml

    from fuzzypi_viz.transforms import FrameTree

    robot = yaml.safe_load((root / 'config' / 'robot.yaml').read_text())['/**']['ros__parameters']
    tree = FrameTree.from_urdf_text(
        (root / robot['urdf_path']).read_text(),
        world_frame=robot['world_frame'],
        base_link=robot['base_link'],
    )
    return layout(tree.links, robot['world_frame'], robot['ee_link'], robot['base_link'])


def main(argv: Sequence[str] | None = None) -> int:
    import os

    parser = argparse.ArgumentParser(prog='foxglove_layout', description=__doc__.split('\n')[0])
    root = Path(os.environ.get('FUZZYPI_ROOT', '.'))
    parser.add_argument('--output', type=Path, default=root / 'config' / 'foxglove_layout.json')
    parser.add_argument('--check', action='store_true', help='fail if the file is not current')
    args = parser.parse_args(argv)
    wanted = text(project_layout(root))
    if args.check:
        current = args.output.read_text() if args.output.is_file() else ''
        if current != wanted:
            print(f'{args.output} is stale: run foxglove_layout', file=sys.stderr)
            return 1
        return 0
    args.output.write_text(wanted)
    print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
