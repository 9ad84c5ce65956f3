"""The max-margin caging program (CasADi; solved by SQP + DAQP or IPOPT); the
only package that imports casadi.

:func:`cage_program` builds one program per structure (shape, N, L) with the
geometry as CasADi parameters and caches it, so design sweeps solve the same
compiled program with new numbers.
"""

from cageopt.nlp.program import CageProgram, SolveOutcome, SolverStatus, cage_program

__all__ = ["CageProgram", "SolveOutcome", "SolverStatus", "cage_program"]
