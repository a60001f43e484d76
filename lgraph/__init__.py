"""lgraph: linear graphs of physical systems to state equations, symbolically and fast."""
