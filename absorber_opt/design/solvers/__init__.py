"""Solvers of a :class:`~absorber_opt.design.problem.DesignProblem`: IPOPT, exterior penalty."""
