# Tabletop demos of the eight seen tasks (A-H), written by `lovmm demos --task T --split train|val ...`
# into data/demos, sampled CLIPort's way as the paper trains (a task, then one of its episodes,
# then one of its steps; `uniform` = every step alike, `task-balanced` = a task, then any of its steps).
data:
  class_path: lovmm.data.datasets.DemoDataModule
  init_args:
    # the model's resolution (demos are block-reduced as they are loaded; null: as rendered)
    image_shape: ${oc.select:model.image_shape,null}
    place_fine_shape: ${oc.select:model.se3.fine_shape,null}  # the finer place image an se3-local head reads, if any
    root: data/demos
    tasks:
      - sofa-pack-boxes
      - sofa-pack-google-group
      - sofa-chair-pack-google-seq
      - sofa-chair-assemble-kits
      - carpet-bed-pack-shapes
      - carpet-bed-put-block-in-bowl
      - carpet-bed-pack-shapes-6dof
      - carpet-bed-put-block-in-bowl-6dof
    n_demos: 100
    sampling: cliport
    augmentations: [se2, photometric]
    batch_size: 8
    num_workers: 2
