#!/usr/bin/env bash
# Make the virtual environment: torch (CPU wheel, pinned) first, then the project.
set -euo pipefail
PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv}
[ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV"
"$VENV/bin/pip" install --quiet --upgrade pip
"$VENV/bin/pip" install --quiet torch==2.13.0
"$VENV/bin/pip" install --quiet -e ".[dev]"
# BlazePose, recon-prepare's person initialiser: mediapipe 0.10.21 is the last wheel that
# ships its .tflite models. --no-deps because it pins numpy<2 while rerun-sdk needs numpy>=2
# (it runs correctly on numpy 2), and so that opencv-contrib-python (it would replace the
# headless cv2) and jax stay out; its other needs are installed first. `pip check` therefore
# reports the numpy pin and those left-out packages.
"$VENV/bin/pip" install --quiet absl-py "attrs>=19.1.0" "flatbuffers>=2.0" "protobuf>=4.25.3,<5"
"$VENV/bin/pip" install --quiet --no-deps mediapipe==0.10.21
echo "environment ready in $VENV"
