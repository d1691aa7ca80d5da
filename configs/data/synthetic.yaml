# Synthetic blocks-and-bowls data at the paper's 320 x 160 (a test fixture; learnable).
data:
  class_path: lovmm.data.synthetic.SyntheticDataModule
  init_args:
    image_size: [320, 160]
    n_train: 2000
    n_val: 100
    augmentations: [se2, photometric]
    batch_size: 8
model:
  image_shape: [320, 160]
