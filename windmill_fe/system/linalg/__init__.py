"""Every LU and eigen kernel of the package: the union sparsity pattern of M, C, G, K and the
shifted operators, sparse, band and dense LU factorisations with located failures (and the
plain sparse-or-dense :class:`LU` of the reductions and time integrators), the dense quadratic
eigen-solver (equilibrated, massless DOFs condensed), the Krylov–Schur shift-invert
eigen-solver, residual checks and inertia counts, and the one undamped-eigen path
(:func:`lowest_modes`, K φ = ω² M φ with massless DOFs condensed statically) used by the modal
truncation and every Craig–Bampton basis. windmill_fe/linear/__init__.py's module docstring
describes the methods of the linear analyses.

Modules: :mod:`~windmill_fe.system.linalg.lu`, :mod:`~windmill_fe.system.linalg.eigen`,
:mod:`~windmill_fe.system.linalg.undamped`, :mod:`~windmill_fe.system.linalg.blas`,
:mod:`~windmill_fe.system.linalg.compiled` (numba kernels on band matrices); every
public name is importable from here. (Module constants such as ``DENSE_LU_MIN_DOFS`` are read
by the submodule that defines them: set them there.)
"""
from __future__ import annotations

from windmill_fe.system.linalg.blas import one_blas_thread, single_blas
from windmill_fe.system.linalg.lu import (Pattern, SpeedMatrices, DENSE_LU_MIN_DOFS,
                                          DENSE_LU_FILL, DENSE_LU_MAX_DOFS, DenseLU, splu_factor,
                                          SingularMatrixError, BAND_MAX, BandLU, factor,
                                          factor_general, as_dense, symmetric_part, LU)
from windmill_fe.system.linalg.eigen import (EigenPairs, massless_static, massless_static_sparse,
                                             dense_qep, krylov_schur, arpack_eigs, norm1,
                                             backward_errors,
                                             backward_errors_of, rayleigh_polish, rayleigh_polish_of,
                                             real_times_complex, negative_count)
from windmill_fe.system.linalg.compiled import (band_arnoldi_expander, band_negative_count,
                                                use_compiled)
from windmill_fe.system.linalg.undamped import (DENSE_EIG_MAX, massless_dofs, static_condensation,
                                                lowest_modes, UndampedModesError,
                                                all_undamped_modes, lowest_undamped_modes)

__all__ = ["one_blas_thread", "single_blas", "Pattern", "SpeedMatrices", "DENSE_LU_MIN_DOFS",
           "DENSE_LU_FILL", "DENSE_LU_MAX_DOFS", "DenseLU", "splu_factor", "SingularMatrixError",
           "BAND_MAX", "BandLU", "factor", "factor_general", "as_dense", "symmetric_part", "LU",
           "EigenPairs", "massless_static", "massless_static_sparse", "dense_qep", "krylov_schur",
           "arpack_eigs", "norm1", "backward_errors", "backward_errors_of", "rayleigh_polish",
           "rayleigh_polish_of", "real_times_complex",
           "negative_count", "band_arnoldi_expander", "band_negative_count",
           "use_compiled",
           "DENSE_EIG_MAX", "massless_dofs", "static_condensation", "lowest_modes",
           "UndampedModesError", "all_undamped_modes", "lowest_undamped_modes"]
