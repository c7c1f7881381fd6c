"""Running agents on the simulator and writing run folders (docs/training.md)."""
