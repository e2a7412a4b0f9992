"""The frictionless contact model (Section II, V-A): wrenches, the faces of P_w and Q (eq. 4-5),
the force space (Def. 5, Prop. 2), and the faces as affine maps of the torques."""
