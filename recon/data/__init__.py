"""Data: the synthetic ground-truth benchmark (``recon-synth``), the per-person regressor
output format (``recon-humans/1``) and the built-in default suite."""
