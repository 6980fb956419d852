"""From a design to its score: build the fingers (``fingers``; their files:
``finger_files``), derive the contact parameters (``contact``), run the trial set on the
workers (``parallel``, ``worker``), score the trials (``scoring``) with the quality
indices and the objective (``quality``); ``evaluator`` ties these together into the
records an evaluation keeps (``records``)."""
