"""The six degrees of freedom of a node, in the order every vector and matrix of the model uses.

Node-major numbering: DOF ``k`` of node ``i`` is entry ``N_DOF * i + k`` of q, v, a, g and of
the band matrices. The frame (docs/model.md, "Frame and unknowns"): x along the hole from the
heel to the bit, y vertical (up), z horizontal across the hole.
"""

from __future__ import annotations

N_DOF = 6
U = 0  # axial displacement u [m]
V = 1  # lateral displacement v, vertical (y) [m]
W = 2  # lateral displacement w, horizontal (z) [m]
TX = 3  # torsion angle θx [rad]
TY = 4  # bending rotation θy (about y) [rad]
TZ = 5  # bending rotation θz (about z) [rad]

NAMES = ("u", "v", "w", "theta_x", "theta_y", "theta_z")
INDEX = {name: k for k, name in enumerate(NAMES)}

__all__ = ["INDEX", "NAMES", "N_DOF", "TX", "TY", "TZ", "U", "V", "W"]
