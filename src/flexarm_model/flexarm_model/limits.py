"""Caps on the sizes of requests, shared by the library, the command line and the nodes.

One source for each limit, so that ``flexarm linearize --points`` and the
controller node's ``n_points`` parameter refuse the same values.
"""

#: Most linearization points of a gain schedule (paper: 13). Each point is one
#: LINEAR evaluation with an eigenproblem; 1000 is far beyond any useful schedule.
MAX_LINEARIZATIONS = 1000
