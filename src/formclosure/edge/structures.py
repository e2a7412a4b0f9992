"""The optimality structures of Algorithm 2 (which torques are free, which faces are active)."""

STRUCTURES = (
    "all contacts at extremes",
    "one free torque, two equal faces",
    "two free torques, three equal faces",
    "two free torques, two equal faces (F = 0)",
    "three free torques",
    "deepest point of the closure region",
)
