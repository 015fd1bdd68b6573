"""The study: games (Algorithm 1 and the joint baseline), seeds and session records."""
