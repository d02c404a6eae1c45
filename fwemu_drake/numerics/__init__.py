"""Scalar-generic mathematics with no knowledge of the vehicles: rotations, Taylor jets, Hermite segments."""
