"""Geometry in numpy for the prover: distances, sound bounds, rotations and orientation cells."""
