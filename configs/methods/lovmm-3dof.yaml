# Table III's 3-DoF ablation: no SE(3) heads (an SE(2) place, z from the heightmap, roll = pitch = 0).
name: lovmm-3dof
label: "LOVMM 3-DoF ablation (tiny)"
configs: [configs/tiny.yaml, configs/ablations/3dof.yaml]
