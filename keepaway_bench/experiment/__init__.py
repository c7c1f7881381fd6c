"""Running agents on the simulator and writing run folders (DESIGN.md §5)."""
