# Vehicle types by name. Every key is a vehicle parameter of docs/formats.md in SI units; a key left
# out takes the RBK default. `rbk` is the paper's robot (docs/formats.md marks the assumed values).
vehicles:
  rbk: {}
  rbk-wet-floor:
    friction_coefficient: 0.3
