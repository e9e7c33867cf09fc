"""The PyBullet twin of the MuJoCo world (pipeline/sim), built from the same sources of truth:
`BulletDexEnv` (pipeline.crosssim.env) keeps DexEnv's contract, so policies run in both (docs/crosssim.md)."""
