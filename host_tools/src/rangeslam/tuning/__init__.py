"""tune-profile: Bayesian optimisation (Sobol design, then GP log-EI) of the core's parameters
against ground-truth maps. numpy + scipy only; see docs/tuning.md."""
