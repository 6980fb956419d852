"""From a design to its score: build the fingers (``fingers``), derive the contact
parameters (``contact``), run the trial set on the workers (``parallel``) and compute the
quality indices and the objective (``quality``); ``evaluator`` ties these together."""
