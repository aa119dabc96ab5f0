"""Stage 7, design: from a configuration to recommended, verified shunts and the files a user builds from.

* :mod:`.search` -- the host model, the candidate shunts, the as-built robust search and checks,
  the recommendation;
* :mod:`.pipeline` -- the main job (:func:`~.pipeline.run_design`) as a sequence of stages;
* :mod:`.report` -- summary table, JSON and figures.
"""
