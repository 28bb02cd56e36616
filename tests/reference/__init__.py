"""The numpy implementations the compiled kernels replaced (as of commit da6c1d0), kept only as
the parity tests' oracles: each kernel must agree with its original to 1e-9 on recorded
inputs (tests/data/stairs_inputs.npz)."""
