# SMPL-X needs its licensed model files: body.model_path=/path/to/smplx
model: smplx
model_path: null
