# Experiment stage ([experiment]): the experimental bifurcation diagram from the steady-state
# logs (the paper's Section 5.1 procedure).
