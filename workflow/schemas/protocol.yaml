# The paper's protocol: every value that the paper (Wang & Chen, shared/paper/flynn.tex) fixes,
# or, where it is silent, the authors' code (shared/reference-facts.md, "facts" below), each
# with its source. `flynn protocol` compares a resolved configuration with it.
#
# Keys name resolved values (flynn.protocol.effective_values):
#   a.b.c                       a key of the resolved config (config.yaml + overlays)
#   dagger.<model>.<field>      the DAgger setting that model trains with, after the per-family
#                               sections (dagger.connectome / dagger.vision) are applied
#   code.<module>.<NAME>        a constant of the code (not configurable)
#   open.<name>                 a part of the protocol the pipeline does not implement;
#                               `here` says what it does instead (always a deviation)
# Values: a number matches within 1e-9 relative; lists element-wise.
protocol:
  # Wiring (paper "Connectome", data-sources.md)
  - {key: connectome.source, paper: flywire, source: "paper: FlyWire FAFB v783 connectome"}
  - {key: connectome.min_synapses, paper: 5, source: "paper: connections of >= 5 synapses (Codex v783 threshold)"}
  - {key: connectome.spectral_radius, paper: 0.9, source: "facts 1: W rescaled to spectral radius 0.9"}
  - {key: connectome.ports.jo_type_prefixes, paper: [JO-C, JO-E], source: "facts 2: JO-C_and_JO-E.csv"}
  - {key: connectome.ports.jo_include_untyped, paper: false, source: "facts 2: JO-C and JO-E neurons only (222; stats.json authors_populations compares)"}
  - {key: connectome.ports.bristle_sub_class, paper: head bristle, source: "paper: head bristle neurons signal collisions"}
  - {key: connectome.ports.bristle_types, paper: [BM_Ant, BM_Fr, BM_FrOr, BM_Or, BM_Vib], source: "paper: bristles on the anterior portion of the head; types of the anterior head after Eichler et al. 2024 Fig. 1A (the authors' lists, 37 left / 40 right, record no types: facts 2; stats.json bristle_selection compares)"}
  # SmallWorldNet (paper "Small-World Model"; facts 7)
  - {key: connectome.smallworld.rewire_p, paper: 0.1, source: "facts 7: rewiring p = 0.1"}
  - {key: connectome.smallworld.louvain_resolution, paper: 1.0, source: "facts 7: python-louvain best_partition, default resolution"}
  - {key: code.flynn.connectome.smallworld.COMMUNITY_METHOD, paper: louvain, source: "facts 7: sensory populations from Louvain communities"}
  - {key: code.flynn.connectome.smallworld.DISTANCE_NAMES, paper: [eye_left->descending, eye_right->descending, jo->descending, bristle_left->descending, bristle_right->descending, eye_left->eye_right, eye_left->jo, eye_left->bristle_left, eye_left->bristle_right, eye_right->jo, eye_right->bristle_left, eye_right->bristle_right, jo->bristle_left, jo->bristle_right, bristle_left->bristle_right], source: "facts 7: 5 sensory -> DN means and the 10 inter-modality means, squared errors summed"}
  # RNN (paper eq. 1; facts 1 and 3)
  - {key: models.connectome.alpha_init, paper: 0.792, source: "facts 1: leak logits log(0.2/0.8), update rate 0.208"}
  - {key: models.connectome.alpha_min, paper: 0.01, source: "facts 1: alpha = 0.01 + 0.98 sigmoid(logit)"}
  - {key: models.connectome.alpha_max, paper: 0.99, source: "facts 1"}
  - {key: models.connectome.wind_hidden, paper: 128, source: "facts 2: wind MLP 2 -> 128 -> n_JO"}
  - {key: models.connectome.readout_hidden, paper: [128, 64], source: "facts 2: readout N_DN -> 128 -> 64 -> 2"}
  # CNN baselines (paper "Baselines"; facts 6)
  - {key: models.vision.image_side, paper: 30, source: "paper: images down-sampled to 30 x 30 pixels"}
  - {key: models.vision.gru_hidden, paper: 256, source: "facts 6: GRU(256)"}
  - {key: models.vision.pretrained, paper: imagenet, source: "facts 8: torchvision DEFAULT (ImageNet) weights, stem re-initialised"}
  # DAgger (paper "Model Training"; facts 5 and 6)
  - {key: dagger.iterations, paper: 4, source: "paper: four training iterations"}
  - {key: dagger.episodes_per_iteration, paper: 500, source: "paper: 500 new episodes per iteration"}
  - {key: dagger.beta, paper: [1.0, 0.5, 0.0, 0.0], source: "paper: mixing ratio 1.0, then -0.5 per iteration"}
  - {key: dagger.noise, paper: [0.5, 0.3, 0.1, 0.0], source: "paper: noise 0.5 x max wheel speed, -0.2 per iteration"}
  - {key: dagger.noise_hold_steps, paper: 50, source: "paper: noise for 50 consecutive steps ..."}
  - {key: dagger.noise_period_steps, paper: 60, source: "paper: ... every 60 steps"}
  - {key: dagger.unequal_budgets, paper: false, source: "paper: the baselines are trained mostly in the same way as FLYNN"}
  - {key: dagger.max_steps, paper: 600, source: "facts 4: max_episode_steps 600 (12 s at 50 Hz) for every episode of the env DAgger collects in"}
  - {key: dagger.buffer_capacity, paper: 10000, source: "facts 6: FIFO of 10,000 chunks per category"}
  - {key: dagger.accumulation, paper: 2, source: "facts 6: batch 64 x accumulation 2 = 128"}
  - {key: dagger.flynn.train_steps, paper: 300, source: "paper: 300 training steps per iteration"}
  - {key: dagger.flynn.batch_chunks, paper: 128, source: "paper: each step of 128 batches"}
  - {key: dagger.flynn.learning_rate, paper: 0.0003, source: "facts 3: shared_config.LR 3e-4 (the paper states none)"}
  - {key: dagger.flynn.burn_in, paper: 50, source: "facts 3: T_BURN 50"}
  - {key: dagger.flynn.unroll, paper: 80, source: "facts 3: T_UNROLL 80"}
  - {key: dagger.flynn.stride, paper: 50, source: "facts 6: stride 50"}
  - {key: dagger.flynn.grad_clip, paper: 2.0, source: "facts 6: gradient-norm clip 2.0"}
  - {key: dagger.flynn.ratios, paper: {straight: 0.2, turn: 0.25, collision: 0.2, pre_collision: 0.25, start: 0.1}, source: "facts 6: FLYNN ratios"}
  - {key: dagger.flynn.camera_dropout, paper: [0.0, 0.0, 0.0], source: "paper: FLYNN is trained without camera dropout"}
  - {key: dagger.smallworld.train_steps, paper: 300, source: "paper: same DAgger framework"}
  - {key: dagger.smallworld.batch_chunks, paper: 128, source: "paper"}
  - {key: dagger.smallworld.learning_rate, paper: 0.0003, source: "facts 3"}
  - {key: dagger.smallworld.burn_in, paper: 50, source: "facts 3"}
  - {key: dagger.smallworld.unroll, paper: 80, source: "facts 3"}
  - {key: dagger.smallworld.camera_dropout, paper: [0.0, 0.0, 0.0], source: "paper: without camera dropout"}
  # The rewired fly wiring is a control beyond the paper (issue 20): it must train exactly as FLYNN.
  - {key: connectome.rewired.swaps_per_edge, paper: 10, source: "beyond the paper (issue 20): 10 x E degree-preserving swaps"}
  - {key: dagger.rewired.train_steps, paper: 300, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.batch_chunks, paper: 128, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.learning_rate, paper: 0.0003, source: "beyond the paper: trained as FLYNN (facts 3)"}
  - {key: dagger.rewired.burn_in, paper: 50, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.unroll, paper: 80, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.stride, paper: 50, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.grad_clip, paper: 2.0, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.ratios, paper: {straight: 0.2, turn: 0.25, collision: 0.2, pre_collision: 0.25, start: 0.1}, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.camera_dropout, paper: [0.0, 0.0, 0.0], source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.efficientnet.train_steps, paper: 300, source: "paper: same DAgger framework; facts 6: 4 x 500 x 300"}
  - {key: dagger.efficientnet.batch_chunks, paper: 128, source: "paper; facts 6: batch 64 x accumulation 2"}
  - {key: dagger.efficientnet.learning_rate, paper: 0.0001, source: "facts 6: LR 1e-4 (the paper states none)"}
  - {key: dagger.efficientnet.burn_in, paper: 32, source: "facts 6: T_BURN 32"}
  - {key: dagger.efficientnet.unroll, paper: 40, source: "facts 6: T_UNROLL 40"}
  - {key: dagger.efficientnet.stride, paper: 32, source: "facts 6: stride 32"}
  - {key: dagger.efficientnet.grad_clip, paper: 1.0, source: "facts 6: gradient clip 1.0"}
  - {key: dagger.efficientnet.camera_dropout, paper: [0.2, 0.2, 0.2], source: "paper: 20 % left, 20 % right, 20 % both off"}
  - {key: dagger.mobilenet.train_steps, paper: 300, source: "paper"}
  - {key: dagger.mobilenet.batch_chunks, paper: 128, source: "paper"}
  - {key: dagger.mobilenet.learning_rate, paper: 0.0001, source: "facts 6"}
  - {key: dagger.mobilenet.burn_in, paper: 32, source: "facts 6"}
  - {key: dagger.mobilenet.unroll, paper: 40, source: "facts 6"}
  - {key: dagger.mobilenet.camera_dropout, paper: [0.2, 0.2, 0.2], source: "paper"}
  # Evaluation (paper "Results")
  - {key: evaluation.episodes, paper: 300, source: "paper: the same 300 randomized episodes"}
  - {key: evaluation.conditions, paper: [checker, realistic, left_eye, right_eye, blind], source: "paper: Table I rows"}
  - {key: evaluation.max_steps, paper: 600, source: "paper: target reached within 600 steps"}
  - {key: analysis.components, paper: 10, source: "paper: 10 principal components"}
  # Arena and robot (facts 4; constants of the code)
  - {key: code.flynn.env.arena.GOAL_RADIUS, paper: 0.8, source: "facts 4/9: success within 0.8 m"}
  - {key: code.flynn.env.arena.N_OBSTACLES, paper: 20, source: "facts 4: exactly 20 cylinders"}
  - {key: code.flynn.env.arena.OBSTACLE_RADIUS, paper: 0.4, source: "facts 4"}
  - {key: code.flynn.env.arena.ARENA_HALF, paper: 7.0, source: "facts 4: 14 x 14 m arena"}
  - {key: code.flynn.env.arena.IMAGE_SIZE, paper: 128, source: "paper: cameras of 128 x 128 pixels"}
  - {key: code.flynn.env.arena.CAMERA_FOV_DEG, paper: 120.0, source: "paper: two 120-degree cameras"}
  - {key: code.flynn.env.arena.CONTROL_DT, paper: 0.02, source: "facts 4: 50 Hz control"}
