# The fine heads with the head's window centre jittered in training (up to 3 fine pixels).
name: lovmm-se3fine-jitter
label: "LOVMM (tiny, fine se3-local heads, window jitter)"
configs: [configs/tiny.yaml, configs/plugins/se3_local_fine_jitter.yaml]
