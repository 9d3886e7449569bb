"""``kcmk3d``: Lee 2013's Kalman-based constrained multiple-kernel tracker on the
16-vertex deformable vehicle model (docs/kcmk3d.md)."""
