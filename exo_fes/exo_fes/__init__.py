"""Hybrid FES controllers and the stimulator allocator with its output safety layer."""
