# Work shared between jobs (suite rendering, detection, inpainting, SDF grids), by content key.
dir: ${oc.env:RECON_CACHE_DIR,${oc.env:HOME,.}/.cache/recon}
enabled: true
