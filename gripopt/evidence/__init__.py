"""Evidence beside the optimum: offset sweeps (``sweeps``), simulation beside real trials
and the real trials reader (``sim_vs_real``), standard finger concepts side by side
(``baselines``) and the second engine's verdict on the same trials (``crosscheck``)."""
