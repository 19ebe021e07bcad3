# Continuation stage ([continuation]): equilibria and periodic orbits followed in u_c.
