"""``robolab node list | info``: ros2node's verbs and output shapes (Jazzy).

``list``: the full names of the nodes on the domain, sorted, one per line (hidden nodes,
whose name starts with '_', only with ``--all``). ``info NODE``::

    /NODE
      Subscribers:
        /topic: pkg/msg/Type
      Publishers:
        ...
      Service Servers:
      Service Clients:
      Action Servers:
      Action Clients:

an empty section printing an empty line, as ``ros2 node info`` does.
"""

import sys
from collections import Counter

from robolab_ros.ros.introspection.graph import is_hidden_name


def list_nodes(g, include_hidden=False, count=False, out=sys.stdout, err=sys.stderr):
    g.settle()
    names = g.nodes(include_hidden)
    if any(c > 1 for c in Counter(names).values()):
        print('WARNING: Be aware that there are nodes in the graph that share an exact name, '
              'which can have unintended side effects.', file=err)
    if count:
        print(len(names), file=out)
        return
    for name in names:
        print(name, file=out)


def _section(title, names_and_types, include_hidden, out):
    print(f'  {title}:', file=out)
    rows = sorted((n, t) for n, t in names_and_types if include_hidden or not is_hidden_name(n))
    print(*[f'    {n}: {", ".join(t)}' for n, t in rows], sep='\n', file=out)


def info(g, node, include_hidden=False, out=sys.stdout):
    from rclpy.action import (get_action_client_names_and_types_by_node,
                              get_action_server_names_and_types_by_node)
    name, ns = g.find_node(node)
    g.settle(min_s=0.0)  # the node's endpoints may trail its participant
    n = g.node
    print(ns.rstrip('/') + '/' + name, file=out)
    _section('Subscribers', n.get_subscriber_names_and_types_by_node(name, ns),
             include_hidden, out)
    _section('Publishers', n.get_publisher_names_and_types_by_node(name, ns), include_hidden,
             out)
    _section('Service Servers', n.get_service_names_and_types_by_node(name, ns),
             include_hidden, out)
    _section('Service Clients', n.get_client_names_and_types_by_node(name, ns),
             include_hidden, out)
    _section('Action Servers', get_action_server_names_and_types_by_node(n, name, ns),
             include_hidden, out)
    _section('Action Clients', get_action_client_names_and_types_by_node(n, name, ns),
             include_hidden, out)
