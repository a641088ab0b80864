"""Shipped sweep specs: `auv-mj sweep NAME` runs auv_mj/sweeps/NAME.toml (docs/sweeps.md)."""
