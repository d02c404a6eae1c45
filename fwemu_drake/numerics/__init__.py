"""Scalar-generic mathematics with no knowledge of the vehicles: rotations (``rotation``), Taylor jets
(``jets``), Taylor-mode code generation from traced functions (``taylor_tape``), Hermite segments (``hermite``)."""
