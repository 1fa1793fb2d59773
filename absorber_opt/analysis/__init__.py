"""Analysis of models and measurements: state space and FRFs, identification, correlation."""
