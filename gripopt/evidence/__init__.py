"""Evidence beside the optimum: offset sweeps (``sweeps``, their trial sets in
``sweep_sets``), simulation beside real trials (the per-offset ``outcomes``, the
``real_trials`` reader, the ``success_filter`` and the ``agreement`` measures), standard
finger concepts side by side (``baselines``) and the second engine's verdict on the same
trials (``crosscheck``)."""
