"""The shipped viewer layouts name only topics of the topic table, with the types they expect.

Each layout is parsed as its tool reads it (RViz: YAML; Foxglove: JSON; PlotJuggler: XML), every
topic it names is looked up in :data:`vtol_tracking.ros.topics.TOPICS`, the type the display or
panel needs is compared with the table's, and every field path a plot reads is resolved through
the message classes down to a number. RViz subscriptions must also be QoS-compatible with what
the table says the publisher offers.
"""

from __future__ import annotations

import importlib
import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from vtol_tracking.ros import topics

REPO = Path(__file__).resolve().parents[2]
RVIZ = REPO / 'config' / 'rviz' / 'vtol_tracking.rviz'
FOXGLOVE = REPO / 'config' / 'foxglove' / 'vtol_tracking.json'
PLOTJUGGLER = REPO / 'config' / 'plotjuggler' / 'vtol_tracking.xml'

NUMERIC = {
    'double',
    'float',
    'int8',
    'uint8',
    'int16',
    'uint16',
    'int32',
    'uint32',
    'int64',
    'uint64',
    'octet',
    'boolean',
}


def _entry(name: str) -> topics.Topic:
    """The table's entry for a layout's (absolute) topic name."""
    t = topics.BY_NAME.get(name) or topics.BY_NAME.get(name.lstrip('/'))
    assert t is not None, f'{name} is not in vtol_tracking.ros.topics.TOPICS'
    return t


def _msg_class(typ: str):
    pkg, _, name = typ.replace('/msg/', '/').partition('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def field_type(msgtype: str, path: list) -> str:
    """The rosidl type of ``path`` (field names) inside ``msgtype`` ('pkg/msg/Type')."""
    typ = msgtype
    for i, f in enumerate(path):
        if typ in NUMERIC or typ.startswith('sequence<') or '[' in typ:
            raise KeyError(f'{msgtype}: {".".join(path[:i])} ({typ}) has no field {f!r}')
        fields = _msg_class(typ).get_fields_and_field_types()
        if f not in fields:
            raise KeyError(f'{msgtype}: no field {".".join(path[: i + 1])} (has {sorted(fields)})')
        typ = fields[f]
    return typ


def assert_numeric(msgtype: str, path: list, derived=()) -> None:
    """``path`` ends in a number; ``derived`` names a tool computes from its parent (e.g.
    PlotJuggler's roll/pitch/yaw of a Quaternion)."""
    if path and path[-1] in derived:
        parent = field_type(msgtype, path[:-1])
        assert parent == derived[path[-1]], f'{msgtype}.{".".join(path)}: parent is {parent}'
        return
    typ = field_type(msgtype, path)
    assert typ in NUMERIC, f'{msgtype}.{".".join(path)} is {typ}, not a number'


def test_the_field_checker_rejects_what_does_not_exist():
    assert_numeric('geometry_msgs/msg/WrenchStamped', ['wrench', 'force', 'z'])
    with pytest.raises(KeyError, match='no field vector.w'):
        assert_numeric('geometry_msgs/msg/Vector3Stamped', ['vector', 'w'])
    with pytest.raises(AssertionError, match='not a number'):
        assert_numeric('geometry_msgs/msg/PoseStamped', ['pose', 'position'])


# --- RViz ----------------------------------------------------------------------------------------
#: display class -> the type it subscribes to
RVIZ_TYPES = {
    'rviz_default_plugins/MarkerArray': 'visualization_msgs/msg/MarkerArray',
    'rviz_default_plugins/Path': 'nav_msgs/msg/Path',
    'rviz_default_plugins/Pose': 'geometry_msgs/msg/PoseStamped',
    'rviz_default_plugins/Odometry': 'nav_msgs/msg/Odometry',
    'rviz_default_plugins/Wrench': 'geometry_msgs/msg/WrenchStamped',
}
#: displays without a topic
RVIZ_PLAIN = {'rviz_default_plugins/Grid', 'rviz_default_plugins/Axes'}


def _rviz_displays():
    doc = yaml.safe_load(RVIZ.read_text())
    return doc, doc['Visualization Manager']['Displays']


def test_rviz_displays_subscribe_to_table_topics_with_their_types_and_compatible_qos():
    doc, displays = _rviz_displays()
    seen = set()
    for d in displays:
        cls = d['Class']
        if cls in RVIZ_PLAIN:
            continue
        if cls == 'rviz_default_plugins/TF':  # subscribes /tf (and /tf_static) itself
            assert _entry('/tf').msgtype == 'tf2_msgs/msg/TFMessage'
            seen.add('/tf')
            continue
        assert cls in RVIZ_TYPES, f'display {d["Name"]!r}: class {cls} not checked by this test'
        q = d['Topic']
        name = q['Value']
        assert name.startswith('/'), f'{d["Name"]}: RViz resolves relative names in its own node'
        t = _entry(name)
        assert t.msgtype == RVIZ_TYPES[cls], (d['Name'], t.msgtype)
        # request / offer: a reliable or transient-local subscription needs the same offered
        if q['Reliability Policy'] == 'Reliable':
            assert t.qos.reliable, f'{name}: RViz asks reliable, the publisher is best effort'
        if q['Durability Policy'] == 'Transient Local':
            assert t.qos.transient_local, f'{name}: RViz asks transient local, not offered'
        assert q['History Policy'] == 'Keep Last' and q['Depth'] >= 1
        seen.add(name)
    assert {'/visualization/markers', '/controller/markers', '/reference/path', '/pose'} <= seen
    assert '/ground_truth/odom' in seen and '/tf' in seen


def test_rviz_frames_are_the_nodes_default_frames():
    from vtol_tracking.config import PARAMETERS

    default = {p.name: p.default for p in PARAMETERS}
    doc, _ = _rviz_displays()
    vm = doc['Visualization Manager']
    assert vm['Global Options']['Fixed Frame'] == default['world_frame']
    targets = {v.get('Target Frame') for v in vm['Views']['Saved']}
    assert default['body_frame'] in targets  # the follow view; base_link comes from /tf
    assert topics.TF.frame.startswith('`world_frame` -> `body_frame`')


# --- Foxglove ------------------------------------------------------------------------------------
SCRIPT_PREFIX = '/studio_script/'
#: what the 3D panel draws from a topic
FOXGLOVE_3D = {
    'visualization_msgs/msg/MarkerArray',
    'nav_msgs/msg/Path',
    'geometry_msgs/msg/PoseStamped',
    'nav_msgs/msg/Odometry',
    'tf2_msgs/msg/TFMessage',
}


def _top_level_fields(src: str, start: str) -> set:
    """Field names at the top level of the TypeScript object type that opens at ``start``."""
    i = src.index(start) + len(start)
    depth, names, token = 1, set(), ''
    while depth:
        ch = src[i]
        if ch == '{':
            depth += 1
        elif ch == '}':
            depth -= 1
        elif ch == ':' and depth == 1:
            names.add(token.split()[-1] if token.split() else '')
        if ch in ';{}\n,' and depth >= 1:
            token = ''
        elif ch != ':':
            token += ch
        i += 1
    return names - {''}


def _foxglove():
    doc = json.loads(FOXGLOVE.read_text())
    scripts = {}
    for node in doc['userNodes'].values():
        src = node['sourceCode']
        out = re.search(r'export const output = "([^"]+)"', src).group(1)
        inputs = json.loads(re.search(r'export const inputs = (\[[^\]]*\])', src).group(1))
        fields = _top_level_fields(src, 'type Output = {')
        scripts[out] = (inputs, fields)
    return doc, scripts


def _panels(doc, kind):
    return {k: v for k, v in doc['configById'].items() if k.split('!')[0] == kind}


def test_foxglove_layout_has_the_panels_and_its_tree_names_only_configured_panels():
    doc, _ = _foxglove()

    def leaves(node):
        if isinstance(node, str):
            yield node
        else:
            yield from leaves(node['first'])
            yield from leaves(node['second'])

    ids = list(leaves(doc['layout']))
    assert sorted(ids) == sorted(doc['configById'])
    kinds = sorted(i.split('!')[0] for i in ids)
    assert kinds == ['3D', 'DiagnosticSummary', 'Plot', 'Plot', 'Plot', 'Plot']
    (diag,) = _panels(doc, 'DiagnosticSummary').values()
    assert _entry(diag['topicToRender']).msgtype == 'diagnostic_msgs/msg/DiagnosticArray'


def test_foxglove_3d_panel_draws_table_topics_it_can_render():
    doc, _ = _foxglove()
    (cfg,) = _panels(doc, '3D').values()
    assert cfg['followTf'] == 'world'
    for name in cfg['topics']:
        assert _entry(name).msgtype in FOXGLOVE_3D, name
    assert {'/visualization/markers', '/controller/markers', '/reference/path'} <= set(
        cfg['topics']
    )


def test_foxglove_plot_paths_resolve_to_numbers_and_scripts_read_table_topics():
    doc, scripts = _foxglove()
    for out, (inputs, _) in scripts.items():
        assert out.startswith(SCRIPT_PREFIX)
        for name in inputs:
            _entry(name)
    plotted = set()
    for pid, cfg in _panels(doc, 'Plot').items():
        for p in cfg['paths']:
            topic, _, path = p['value'].partition('.')
            assert p['timestampMethod'] in ('headerStamp', 'receiveTime')
            if topic.startswith(SCRIPT_PREFIX):
                assert topic in scripts, f'{pid}: {topic} is not a user script output'
                assert path in scripts[topic][1], f'{pid}: {topic} has no field {path}'
            else:
                assert_numeric(_entry(topic).msgtype, path.split('.'))
            plotted.add(p['value'])
    assert '/studio_script/position_error_norm.norm' in plotted  # |e|
    assert '/studio_script/velocity_error.norm' in plotted  # |v~|
    assert '/cmd/wrench.wrench.force.z' in plotted  # thrust
    assert {f'/cmd/wrench.wrench.torque.{c}' for c in 'xyz'} <= plotted
    assert scripts['/studio_script/position_error_norm'][0] == ['/controller/position_error']
    assert set(scripts['/studio_script/velocity_error'][0]) == {
        '/ground_truth/odom',
        '/reference/twist',
    }


# --- PlotJuggler ---------------------------------------------------------------------------------
#: what PlotJuggler's ROS 2 parser adds to a Quaternion
PJ_DERIVED = {k: 'geometry_msgs/Quaternion' for k in ('roll', 'pitch', 'yaw')}


def _pj_series(name: str) -> None:
    """A PlotJuggler series '<topic>/<field>/...' names a number of a table topic."""
    best = None
    for t in topics.TOPICS:
        full = t.name if t.name.startswith('/') else '/' + t.name
        if name.startswith(full + '/') and (best is None or len(full) > len(best[0])):
            best = (full, t)
    assert best is not None, f'{name}: no topic of the table'
    full, t = best
    assert_numeric(t.msgtype, name[len(full) + 1 :].split('/'), PJ_DERIVED)


def test_plotjuggler_tabs_are_the_papers_figures_and_every_curve_resolves():
    root = ET.parse(PLOTJUGGLER).getroot()
    assert root.tag == 'root'
    tabs = [t.get('tab_name') for t in root.iter('Tab')]
    for fig in ('Fig. 2', 'Fig. 3', 'Fig. 4', 'Fig. 5'):
        assert any(t.startswith(fig) for t in tabs), (fig, tabs)
    snippets = {s.get('name'): s for s in root.find('customMathEquations')}
    for s in snippets.values():
        assert s.get('language') == 'lua'
        _pj_series(s.findtext('linked_source').strip())
        for src in s.find('additional_sources') or []:
            _pj_series(src.text.strip())
    assert {'|e|', '|v~|', 'q~1', 'q~2', 'q~3'} <= set(snippets)
    for tab in root.iter('Tab'):
        for split in tab.iter('DockSplitter'):
            areas = [c for c in split if c.tag in ('DockArea', 'DockSplitter')]
            assert int(split.get('count')) == len(areas) == len(split.get('sizes').split(';'))
        for plot in tab.iter('plot'):
            for c in plot.iter('curve'):
                if plot.get('mode') == 'XYPlot':
                    _pj_series(c.get('curve_x'))
                    _pj_series(c.get('curve_y'))
                elif c.get('name') not in snippets:
                    _pj_series(c.get('name'))


def test_plotjuggler_lua_reads_the_sources_it_declares():
    root = ET.parse(PLOTJUGGLER).getroot()
    for s in root.find('customMathEquations'):
        n = len(list(s.find('additional_sources') or []))
        used = {int(v) for v in re.findall(r'\bv(\d+)\b', s.findtext('function'))}
        assert used <= set(range(1, n + 1)), (s.get('name'), used, n)
