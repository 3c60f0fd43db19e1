"""Closed-loop runs of the paper's controller: software-in-the-loop with the generated C, the
continuous-time law with the plant, Theorem 1 checked along trajectories, and Section 5's figures."""
