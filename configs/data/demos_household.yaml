# Household demonstrations (the paper's D_i) of the eight seen OVMM tasks A-H: the robot starts
# at a random pose, navigates with the map and records the oracle's pick/place steps with the
# observations it takes where it stopped. Written by `lovmm demos --task A --split train|val ...`
# (letters or OVMM names) into data/demos-household; sampled CLIPort's way (a task, then one of
# its episodes, then one of its steps), as the paper trains. The quickstart and
# lovmm experiment (configs/experiments/) train on these.
data:
  class_path: lovmm.data.datasets.DemoDataModule
  init_args:
    # the model's resolution (demos are block-reduced as they are loaded; null: as rendered)
    image_shape: ${oc.select:model.image_shape,null}
    place_fine_shape: ${oc.select:model.se3.fine_shape,null}  # the finer place image an se3-local head reads, if any
    root: data/demos-household
    tasks:
      - bedroom-sofa-pack-boxes
      - bedroom-sofa-pack-google-group
      - bedroom-sofa-chair-pack-google-seq
      - bedroom-sofa-chair-assemble-kits
      - livingroom-carpet-bed-pack-shapes
      - livingroom-carpet-bed-put-block-in-bowl
      - livingroom-carpet-bed-pack-shapes-6dof
      - livingroom-carpet-bed-put-block-in-bowl-6dof
    n_demos: 10
    sampling: cliport
    augmentations: [se2, photometric]
    batch_size: 8
    num_workers: 0
