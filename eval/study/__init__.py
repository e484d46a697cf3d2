"""The forced-choice user study: build trials from two runs (``build``), serve them to raters
(``server``, answers in ``store``), export the answers as a responses file and tally them
(``export``, with the statistics in :mod:`eval.forced_choice`). Command line: ``cli``."""
