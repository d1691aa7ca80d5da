# Ablation (paper Table III): crop the input observation around the pick and run the query
# network on each of the k rotated crops (Transporter/CLIPort) instead of cropping its features.
model:
  crop: {name: input}
