"""Studies of an aircraft's pack: what the search engines (:mod:`emodel.search`) find when they are
handed a mission's or a campaign's solves.

- :mod:`~emodel.studies.design`: the main job, the relaxed and the integer-optimal (NS, NP) of a
  mission;
- :mod:`~emodel.studies.campaign_design`: the integer design of a campaign (one pack for several
  missions) and what a design target adds to a mission (pack limits, the relaxed estimate);
- :mod:`~emodel.studies.cells`: the cell as a choice, the best (cell, NS, NP);
- :mod:`~emodel.studies.pareto`: the Pareto front of two missions over integer designs;
- :mod:`~emodel.studies.pack_limits`: pack limits (mass, voltage, cells) turned into a cell's box;
- :mod:`~emodel.studies.thermal`: what the cells' temperature limit did to a study's design (each
  study against itself with the temperature not modelled);
- :mod:`~emodel.studies.mission_sweep`: a mission's response surface over NS x NP;
- :mod:`~emodel.studies.findings`: the paper's measures on response surfaces;
- :mod:`~emodel.studies.bonmin`: an independent MINLP cross-check (CasADi's Bonmin);
- :mod:`~emodel.studies.reports`: the text reports of the studies;
- :mod:`~emodel.studies.plots`, :mod:`~emodel.studies.choice_plots`: their figures (surfaces; the
  cell choice and Pareto fronts).

The public functions are also ``emodel``'s own (``emodel.design``, ``emodel.sweep``,
``emodel.design_cells``, ``emodel.pareto_front``, ``emodel.campaign_design``, ...).
"""
