"""The smallest case the tests run: a few dozen water particles, for tests
of the command line and its progress, not of the physics."""

TINY_TOML = """\
# A few dozen particles, for tests.
[case]
name = "tiny"
dim = 2

[particles]
l0 = 0.01

[time]
end = 0.02
dt = 1e-3

[output]
interval = 0.005

[materials.water]
density = 1000.0
viscosity = 1e-6

[geometry.tank]
min = [0.0, 0.0]
max = [0.06, 0.06]

[[geometry.block]]
material = "water"
min = [0.0, 0.0]
max = [0.04, 0.04]
"""
