"""Material core (the paper's Sec. 2): elastic energy and stress, transport
coefficients, parameter sets, and the closed forms of the hypoplastic regime."""
