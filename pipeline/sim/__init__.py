"""The simulated world: UR3e arm, tactile hands, objects, cameras, scenes and the env."""
