"""3×3 linear algebra for any scalar type (float, AutoDiffXd, Expression, Taylor jets, or columns of samples).

This module owns :func:`det3` and :func:`solve3` (Cramer's rule), which the linearising law and the wind
observer use where ``numpy.linalg`` would not take symbolic or automatic-differentiation scalars.
"""


def det3(A: list) -> object:
    """The determinant of a 3×3 nested list of any scalar type (or columns)."""
    return (A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0])
            + A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]))


def solve3(A: list, b: list) -> list:
    """``x`` (3, as a list) with ``A x = b`` by Cramer's rule; ``A`` 3×3 nested, regular."""
    inverse_det = 1.0 / det3(A)
    return [det3([[b[r] if col == i else A[r][col] for col in range(3)] for r in range(3)]) * inverse_det
            for i in range(3)]
