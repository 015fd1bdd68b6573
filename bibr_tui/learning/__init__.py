"""Learning: per-agent Random Forest policies, rollouts, and the scripted demonstrator."""
