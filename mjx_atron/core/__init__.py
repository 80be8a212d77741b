"""One learning trial: Algorithm 1's learner, its strategies, the trial's pure functions."""
