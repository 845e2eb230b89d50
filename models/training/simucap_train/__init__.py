"""simucap_train: SIMU-Cap's networks, their training on the simucap dataset export, ONNX export
with a manifest, and golden vectors for the Rust runtime. ``python -m simucap_train --help``."""

__version__ = "0.1.0"
