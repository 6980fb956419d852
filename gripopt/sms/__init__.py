"""Part-shaped (Skin Model Shape) fingers: stage 1 (``stage1``: the worst-case mesh, the
envelope over the pose uncertainty and the (B, t) selection) and the rigid finger with
its conformal insert cut by the envelope (``insert``)."""
