"""Readers of a user's inputs: per-person regressor output (``recon-humans/1``), detections
and photographs. The synthetic benchmark (``recon.data``) writes these formats; the pipeline
reads them only through this package."""
