"""The simulated robot: morphologies, the MuJoCo model and its presets, actions, engines."""
