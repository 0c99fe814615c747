"""Linear closed-loop analysis of the simulated cases (issue 18, docs/analysis.md).

``linear``: the sampled loop whatever the vehicle (assembly, eigenvalues and participation,
frequency responses, margins); ``model``: one case at one airspeed (operating point,
Jacobians of the plant and of the controller step); ``case``: a case over the speeds, its
Dataset; ``predictions``: the linear prediction beside the nonlinear run; ``figures``;
``stage``: the rules' entry points.
"""
