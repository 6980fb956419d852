"""Fingers shaped by the part: stage 1 of the Skin Model Shape (SMS) pipeline (``envelope``:
the worst-case mesh and the envelope over the pose uncertainty; ``patches`` and
``sizing``: a (B, t) cell's contact patches and closed-form sizing; ``stage1``: the (B, t)
grid and selection), and the fingers: the rigid finger with its conformal insert cut by
the envelope (``insert``, its cavity in ``cavity``), the nominal-cut finger
(``nominal_cut``), both built side by side (``sides``)."""
