"""make prove: Frama-C proofs over both generated builds' API.

For each build folder (generated/c = double, generated/c_f32 = single) Eva and WP prove, for every
content of the controller's state, gains and inputs (valid, separated pointers, IEEE semantics:
NaN and infinities are values), absence of run-time errors and the contract of pam_ftc.h written in
ACSL in prove/harness/contract.c. plan.py lists each property and the tool that proves it.
"""
