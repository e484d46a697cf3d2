"""Evaluation of reconstructed scenes: metrics, forced-choice study, sweep aggregation and
reports. Import submodules (``from eval import metrics``); this package shadows the builtin
``eval`` only where a module does ``import eval``."""
