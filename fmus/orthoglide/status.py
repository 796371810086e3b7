"""The status codes the compiled kernels return (a module without numba, so that code
calling the kernels can read them without loading the compiler)."""

OK = 0
UNREACHABLE = 1   # a sphere constraint has no solution: |X - B_i| = D4_i impossible
SINGULAR = 2      # a Delta_i or a determinant fell below its threshold
STATUS_TEXT = {OK: "ok", UNREACHABLE: "pose unreachable (outside the legs' reach)",
               SINGULAR: "singular configuration"}
