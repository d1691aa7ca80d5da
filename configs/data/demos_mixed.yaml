# Household and tabletop demos of the seen tasks together: two sources (folders), each with its
# tasks and demos per task. A task is its name, so the household task (OVMM name) and its
# tabletop version are two tasks; CLIPort's sampling draws a task, then an episode, then a step.
data:
  class_path: lovmm.data.datasets.DemoDataModule
  init_args:
    image_shape: ${oc.select:model.image_shape,null}
    place_fine_shape: ${oc.select:model.se3.fine_shape,null}  # the finer place image an se3-local head reads, if any
    root: null
    tasks: null
    sources:
      - root: data/demos-household
        tasks: [bedroom-sofa-pack-boxes, livingroom-carpet-bed-put-block-in-bowl]
        n_demos: 10
      - root: data/demos
        tasks: [sofa-pack-boxes, carpet-bed-put-block-in-bowl]
        n_demos: 10
    n_val_demos: 2
    sampling: cliport
    augmentations: [se2, photometric]
    batch_size: 8
    num_workers: 0
