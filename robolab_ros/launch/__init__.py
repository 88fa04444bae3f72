"""Graph entry scripts and the launcher that starts them.

``GRAPHS`` lists the graph names ``robolab launch`` accepts; each is a module here with a
``GRAPH`` object and a ``main(argv)``.
"""

GRAPHS = ('manipulator', 'vehicle', 'diff_drive')
