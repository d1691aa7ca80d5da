# Transporter6DoF at its published widths (ResNet-43, 29.5 M trained parameters), which replace tiny.yaml's:
# a larger network than the other rows, trained with the same CPU budget (so far fewer steps).
name: transporter6dof
label: "Transporter6DoF (baseline config: published widths, 29.5 M parameters)"
configs: [configs/tiny.yaml, configs/baselines/transporter6dof.yaml]
