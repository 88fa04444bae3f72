"""``robolab param list | get | set | dump | load``: ros2param's verbs over the standard
``rcl_interfaces`` parameter services every ROS 2 node serves (``NODE/list_parameters``,
``get_parameters``, ``set_parameters``, ``describe_parameters``).

Output as ``ros2 param`` prints it (ros2cli ``ros2param/verb/*.py``, Jazzy):

- ``list [NODE]``: ``  name`` per parameter, sorted, under a ``/node:`` line per node when no
  NODE is given; ``--param-type`` adds `` (type: double)``;
- ``get NODE NAME``: ``Double value is: 0.5`` (``Integer``, ``Boolean``, ``String``; arrays:
  ``Double values are: array('d', [...])``);
- ``set NODE NAME VALUE``: ``Set parameter successful``, or on stderr ``Setting parameter
  failed: <the node's reason>`` (exit code 2 here, so scripts see it);
- ``dump NODE``: a ROS 2 parameters file (``node: ros__parameters: ...``, dotted names
  nested) on stdout or ``--output FILE``. The parameters rclpy declares on every node by
  itself (``use_sim_time``, ``start_type_description_service``, ``qos_overrides.*``) are left
  out unless ``--all``: ``robolab launch`` sets ``use_sim_time`` itself, so the default file is
  one ``robolab launch --config`` accepts;
- ``load NODE FILE``: ``Set parameter NAME successful`` / ``Set parameter NAME failed:
  <reason>`` per parameter of the node's section (``node``, ``/node``, or with
  ``--use-wildcard`` also ``/**``).

VALUE is YAML as in ros2 (``0.5`` double, ``5`` integer, ``true``, ``[1.0, 2.0]``, else a
string); a value of the wrong type is rejected by the node, whose reason names both types.
"""

import sys

import yaml

from robolab_ros.ros.introspection.graph import IntrospectionError

BUILTIN_PARAMETERS = ('use_sim_time', 'start_type_description_service')
BUILTIN_PREFIXES = ('qos_overrides.',)

# ParameterType value -> (label of ``ros2 param get``, type name of ``--param-type``)
_TYPES = {
    1: ('Boolean value is:', 'boolean'), 2: ('Integer value is:', 'integer'),
    3: ('Double value is:', 'double'), 4: ('String value is:', 'string'),
    5: ('Byte values are:', 'byte array'), 6: ('Boolean values are:', 'boolean array'),
    7: ('Integer values are:', 'integer array'), 8: ('Double values are:', 'double array'),
    9: ('String values are:', 'string array'), 0: ('Parameter not set.', 'not set'),
}
_FIELDS = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
           5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
           8: 'double_array_value', 9: 'string_array_value'}


def is_builtin(name):
    return name in BUILTIN_PARAMETERS or name.startswith(BUILTIN_PREFIXES)


def list_names(g, node):
    from rcl_interfaces.srv import ListParameters
    return sorted(g.call(ListParameters, f'{node}/list_parameters',
                         ListParameters.Request()).result.names)


def get_values(g, node, names):
    """[ParameterValue] of ``names`` (type NOT_SET for undeclared ones)."""
    from rcl_interfaces.srv import GetParameters
    return list(g.call(GetParameters, f'{node}/get_parameters',
                       GetParameters.Request(names=list(names))).values)


def _node(g, name):
    n, ns = g.find_node(name)
    return ns.rstrip('/') + '/' + n


def list_params(g, node=None, param_type=False, out=sys.stdout):
    from rcl_interfaces.srv import DescribeParameters
    if not node:
        g.settle()  # every node of the domain; one named node is waited for by name
    targets = [_node(g, node)] if node else g.nodes()
    services = {s for s, _ in g.node.get_service_names_and_types()}
    for full in targets:
        if f'{full}/list_parameters' not in services and not node:
            continue  # a node without parameter services
        names = list_names(g, full)
        if not node:
            print(f'{full}:', file=out)
        types = {}
        if param_type:
            resp = g.call(DescribeParameters, f'{full}/describe_parameters',
                          DescribeParameters.Request(names=names))
            types = {d.name: _TYPES.get(d.type, ('', str(d.type)))[1] for d in resp.descriptors}
        for name in names:
            print(f'  {name} (type: {types[name]})' if param_type else f'  {name}', file=out)


def python_value(pvalue):
    """The Python value of a ParameterValue (lists for arrays; None when not set)."""
    field = _FIELDS.get(pvalue.type)
    if field is None:
        return None
    value = getattr(pvalue, field)
    return list(value) if pvalue.type >= 5 else value


def get(g, node, name, hide_type=False, out=sys.stdout):
    full = _node(g, node)
    values = get_values(g, full, [name])
    if not values or values[0].type == 0:
        names = list_names(g, full)
        raise IntrospectionError(f'parameter {name!r} is not set on node {full!r}; its '
                                 f'parameters: {", ".join(names) or "none"}')
    pvalue = values[0]
    label = _TYPES[pvalue.type][0]
    value = getattr(pvalue, _FIELDS[pvalue.type])
    print(value if hide_type else f'{label} {value}', file=out)


def set_param(g, node, name, value_text, out=sys.stdout, err=sys.stderr):
    """Set one parameter from its YAML text; returns 0, or 2 when the node rejects it."""
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import get_parameter_value

    full = _node(g, node)
    request = SetParameters.Request(
        parameters=[Parameter(name=name, value=get_parameter_value(value_text))])
    result = g.call(SetParameters, f'{full}/set_parameters', request).results[0]
    if result.successful:
        print('Set parameter successful' + (f': {result.reason}' if result.reason else ''),
              file=out)
        return 0
    print('Setting parameter failed' + (f': {result.reason}' if result.reason else ''),
          file=err)
    return 2


def parameters_document(full, params):
    """A ROS 2 parameters file's content for node ``full`` ('/node') from [(name, value)]:
    dotted names nested (as ``ros2 param dump``), a root-namespace node keyed 'node' (what
    ``robolab launch --config`` names), any other by its full name (ROS 2 files take both).

    >>> parameters_document('/plant', [('gains.kp', [1.0]), ('gains.kd', 0.5), ('mode', 'x')])
    {'plant': {'ros__parameters': {'gains': {'kp': [1.0], 'kd': 0.5}, 'mode': 'x'}}}
    """
    nested = {}
    for name, value in params:
        parts = name.split('.')
        d = nested
        for part in parts[:-1]:
            d = d.setdefault(part, {})
        d[parts[-1]] = value
    key = full[1:] if full.count('/') == 1 else full
    return {key: {'ros__parameters': nested}}


def dump_document(g, node, include_builtin=False):
    """The parameters file of the running ``node`` (see :func:`parameters_document`)."""
    full = _node(g, node)
    names = [n for n in list_names(g, full) if include_builtin or not is_builtin(n)]
    values = get_values(g, full, names) if names else []
    return parameters_document(full, [(n, python_value(v)) for n, v in zip(names, values)])


def dump(g, node, output=None, include_builtin=False, out=sys.stdout):
    text = yaml.safe_dump(dump_document(g, node, include_builtin), default_flow_style=False,
                          sort_keys=False)
    if output is None:
        print(text, end='', file=out)
        return
    with open(output, 'w') as f:
        f.write(text)
    print(f'Saving to:  {output}', file=out)


def _flatten(prefix, params):
    for k, v in params.items():
        if isinstance(v, dict):
            yield from _flatten(f'{prefix}{k}.', v)
        else:
            yield f'{prefix}{k}', v


def file_parameters(path, full, use_wildcard=False):
    """[(name, value)] for node ``full`` ('/ns/node') from a ROS 2 parameters file."""
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except OSError as exc:
        raise IntrospectionError(f'cannot read parameter file {path!r}: {exc.strerror}') \
            from None
    except yaml.YAMLError as exc:
        raise IntrospectionError(f'parameter file {path!r} is not valid YAML: '
                                 f'{" ".join(str(exc).split())}') from None
    if not isinstance(doc, dict):
        raise IntrospectionError(f'parameter file {path!r} must map node names to '
                                 f'ros__parameters')
    keys = (['/**'] if use_wildcard else []) + [full, full.lstrip('/')]
    found = [k for k in keys if k in doc]
    if not [k for k in found if k != '/**'] and not (use_wildcard and '/**' in doc):
        raise IntrospectionError(f'parameter file {path!r} has no section for node '
                                 f'{full!r}; its sections: {", ".join(map(str, doc))}')
    params = []
    for key in found:
        body = doc[key]
        if not isinstance(body, dict) or not isinstance(body.get('ros__parameters'), dict):
            raise IntrospectionError(f'parameter file {path!r}: section {key!r} must hold a '
                                     f'ros__parameters mapping')
        params += list(_flatten('', body['ros__parameters']))
    return params


def load(g, node, path, use_wildcard=False, out=sys.stdout, err=sys.stderr):
    """Set every parameter of the node's section; returns 0, or 2 if any was rejected."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    full = _node(g, node)
    msgs = []
    for name, value in file_parameters(path, full, use_wildcard):
        try:
            msgs.append(Parameter(name, value=value).to_parameter_msg())
        except (TypeError, ValueError) as exc:
            raise IntrospectionError(f'parameter file {path!r}: {name}: {value!r} is no '
                                     f'parameter value ({exc})') from None
    results = g.call(SetParameters, f'{full}/set_parameters',
                     SetParameters.Request(parameters=msgs)).results
    code = 0
    for msg, result in zip(msgs, results):
        reason = f': {result.reason}' if result.reason else ''
        if result.successful:
            print(f'Set parameter {msg.name} successful{reason}', file=out)
        else:
            print(f'Set parameter {msg.name} failed{reason}', file=err)
            code = 2
    return code
