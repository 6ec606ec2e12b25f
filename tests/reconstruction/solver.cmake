# Tests of the reconstructor and its evaluation (owner: recon-solver).
