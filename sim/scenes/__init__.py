"""Layer 2, scenes: scenes as data (the shipped TOML files beside this file, the dataclasses, one validation
pass) and the catalogue of methods, stabilisations and formulations."""
