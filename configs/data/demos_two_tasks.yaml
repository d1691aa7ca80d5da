# Tabletop demos of two seen tasks: a few demos each from data/demos, sampled CLIPort's way
# (a task, then one of its episodes, then one of its steps).
data:
  class_path: lovmm.data.datasets.DemoDataModule
  init_args:
    # the model's resolution (demos are block-reduced as they are loaded; null: as rendered)
    image_shape: ${oc.select:model.image_shape,null}
    place_fine_shape: ${oc.select:model.se3.fine_shape,null}  # the finer place image an se3-local head reads, if any
    root: data/demos
    tasks: [carpet-bed-put-block-in-bowl, sofa-pack-boxes]
    n_demos: null
    sampling: cliport
    augmentations: [se2, photometric]
    batch_size: 4
    num_workers: 0
