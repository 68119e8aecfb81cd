"""ROV DP controller package: reference model, DP laws, thrust allocation, slew limiter, nodes."""
