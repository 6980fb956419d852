"""Searching the design space: the optimizers (``optimizers``: coordinate descent,
Nelder–Mead, differential evolution) and the content-addressed store of evaluations and
runs that makes runs resumable (``store``)."""
