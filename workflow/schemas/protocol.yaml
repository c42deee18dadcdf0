# The paper's protocol: every value that the paper (Wang & Chen) fixes, or, where it is silent,
# the authors' published code, each with its source. A source names the entries of
# docs/sources.md it rests on (P = the paper, C = the authors' code, D = the FlyWire data;
# P11 = docs/sources.md#p11), and a paper entry wherever the paper states the value.
# `flynn protocol` compares a resolved configuration with it.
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
  # Wiring (paper §II-A/B, the FlyWire data)
  - {key: connectome.source, paper: flywire, source: "P1: FlyWire FAFB v783 connectome"}
  - {key: connectome.min_synapses, paper: 5, source: "P2, D2: connections of >= 5 synapses (Codex v783 threshold on the pair total)"}
  - {key: connectome.spectral_radius, paper: 0.9, source: "C1: W rescaled to spectral radius 0.9"}
  - {key: connectome.ports.jo_type_prefixes, paper: [JO-C, JO-E], source: "P5, C3: JO-C and JO-E neurons (the authors' JO list)"}
  - {key: connectome.ports.jo_include_untyped, paper: false, source: "C3, D3: JO-C and JO-E neurons only (222 of v783's ~484 wind/gravity neurons; stats.json authors_populations compares)"}
  - {key: connectome.ports.bristle_sub_class, paper: head bristle, source: "P6: head bristle neurons signal collisions"}
  - {key: connectome.ports.bristle_types, paper: [BM_Ant, BM_Fr, BM_FrOr, BM_Or, BM_Vib], source: "P6, C3: bristles on the anterior portion of the head; types of the anterior head after Eichler et al. 2024 Fig. 1A (the authors' lists, 37 left / 40 right, record no types; stats.json bristle_selection compares)"}
  # SmallWorldNet (paper §II-E.2; the authors' generator)
  - {key: connectome.smallworld.rewire_p, paper: 0.1, source: "C12: rewiring p = 0.1"}
  - {key: connectome.smallworld.louvain_resolution, paper: 1.0, source: "C13: python-louvain best_partition, default resolution"}
  - {key: code.flynn.connectome.smallworld.COMMUNITY_METHOD, paper: louvain, source: "P18, C13: sensory populations from Louvain communities"}
  - {key: code.flynn.connectome.smallworld.DISTANCE_NAMES, paper: [eye_left->descending, eye_right->descending, jo->descending, bristle_left->descending, bristle_right->descending, eye_left->eye_right, eye_left->jo, eye_left->bristle_left, eye_left->bristle_right, eye_right->jo, eye_right->bristle_left, eye_right->bristle_right, jo->bristle_left, jo->bristle_right, bristle_left->bristle_right], source: "P18, C13: 5 sensory -> DN means and the 10 inter-modality means, squared errors summed"}
  # RNN (paper eq. 1; the authors' model)
  - {key: models.connectome.alpha_init, paper: 0.792, source: "P4, C2: leak logits log(0.2/0.8), update rate 0.208 = 1 - retention"}
  - {key: models.connectome.alpha_min, paper: 0.01, source: "P4, C2: the authors' update rate 0.01 + 0.99 sigmoid(logit) leaves the retention in (0, 0.99); the floor 0.01 is this repository's"}
  - {key: models.connectome.alpha_max, paper: 0.99, source: "C2: update rate at least 0.01, so retention at most 0.99"}
  - {key: models.connectome.wind_hidden, paper: 128, source: "P5, C4: wind MLP 2 -> 128 -> n_JO"}
  - {key: models.connectome.readout_hidden, paper: [128, 64], source: "P7, C4: readout N_DN -> 128 -> 64 -> 2"}
  # CNN baselines (paper §II-E.1; the authors' vision agent)
  - {key: models.vision.image_side, paper: 30, source: "P16: images down-sampled to 30 x 30 pixels"}
  - {key: models.vision.gru_hidden, paper: 256, source: "C8: GRU(256)"}
  - {key: models.vision.pretrained, paper: imagenet, source: "C8: torchvision DEFAULT (ImageNet) weights, stem re-initialised"}
  # DAgger (paper §II-D; the authors' trainers)
  - {key: dagger.iterations, paper: 4, source: "P11: four training iterations"}
  - {key: dagger.episodes_per_iteration, paper: 500, source: "P11: 500 new episodes per iteration"}
  - {key: dagger.beta, paper: [1.0, 0.5, 0.0, 0.0], source: "P12: mixing ratio 1.0, then -0.5 per iteration (floored at 0, as C11)"}
  - {key: dagger.noise, paper: [0.5, 0.3, 0.1, 0.0], source: "P13: noise 0.5 x max wheel speed, -0.2 per iteration"}
  - {key: dagger.noise_hold_steps, paper: 50, source: "P13: noise for 50 consecutive steps ..."}
  - {key: dagger.noise_period_steps, paper: 60, source: "P13: ... every 60 steps"}
  - {key: dagger.unequal_budgets, paper: false, source: "P15: the baselines are trained mostly in the same way as FLYNN"}
  - {key: dagger.max_steps, paper: 600, source: "P21, C10: episodes of at most 600 steps (12 s); the env DAgger collects in has the same limit"}
  - {key: dagger.buffer_capacity, paper: 10000, source: "C6: FIFO of 10,000 chunks per category"}
  - {key: dagger.accumulation, paper: 2, source: "P11, C5: 128 chunks per step = batch 64 x accumulation 2"}
  - {key: dagger.flynn.train_steps, paper: 300, source: "P11: 300 training steps per iteration"}
  - {key: dagger.flynn.batch_chunks, paper: 128, source: "P11: each step of 128 batches"}
  - {key: dagger.flynn.learning_rate, paper: 0.0003, source: "C5: shared_config.LR 3e-4 (the paper states none)"}
  - {key: dagger.flynn.burn_in, paper: 50, source: "C5: T_BURN 50"}
  - {key: dagger.flynn.unroll, paper: 80, source: "C5: T_UNROLL 80"}
  - {key: dagger.flynn.stride, paper: 50, source: "C5: stride 50"}
  - {key: dagger.flynn.grad_clip, paper: 2.0, source: "C5: gradient-norm clip 2.0"}
  - {key: dagger.flynn.ratios, paper: {straight: 0.2, turn: 0.25, collision: 0.2, pre_collision: 0.25, start: 0.1}, source: "P14, C6: FLYNN ratios"}
  - {key: dagger.flynn.camera_dropout, paper: [0.0, 0.0, 0.0], source: "P19: FLYNN is trained without camera dropout"}
  - {key: dagger.smallworld.train_steps, paper: 300, source: "P11, P15: same DAgger framework"}
  - {key: dagger.smallworld.batch_chunks, paper: 128, source: "P11, P15"}
  - {key: dagger.smallworld.learning_rate, paper: 0.0003, source: "C5: the same trainer as FLYNN"}
  - {key: dagger.smallworld.burn_in, paper: 50, source: "C5"}
  - {key: dagger.smallworld.unroll, paper: 80, source: "C5"}
  - {key: dagger.smallworld.camera_dropout, paper: [0.0, 0.0, 0.0], source: "P19: without camera dropout"}
  # The rewired fly wiring is a control beyond the paper: the fly's graph with its pairings
  # shuffled and every neuron's degrees kept, so that FLYNN against it tells the specific wiring
  # from the degree sequence. For that it must train exactly as FLYNN.
  - {key: connectome.rewired.swaps_per_edge, paper: 10, source: "beyond the paper: 10 x E degree-preserving swaps, so that only the pairings differ from the fly's"}
  - {key: dagger.rewired.train_steps, paper: 300, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.batch_chunks, paper: 128, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.learning_rate, paper: 0.0003, source: "beyond the paper: trained as FLYNN (C5)"}
  - {key: dagger.rewired.burn_in, paper: 50, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.unroll, paper: 80, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.stride, paper: 50, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.grad_clip, paper: 2.0, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.ratios, paper: {straight: 0.2, turn: 0.25, collision: 0.2, pre_collision: 0.25, start: 0.1}, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.camera_dropout, paper: [0.0, 0.0, 0.0], source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.efficientnet.train_steps, paper: 300, source: "P11, P16: same DAgger framework; C7: 4 x 500 x 300"}
  - {key: dagger.efficientnet.batch_chunks, paper: 128, source: "P11; C7: batch 64 x accumulation 2"}
  - {key: dagger.efficientnet.learning_rate, paper: 0.0001, source: "C7: LR 1e-4 (the paper states none)"}
  - {key: dagger.efficientnet.burn_in, paper: 32, source: "C7: T_BURN 32"}
  - {key: dagger.efficientnet.unroll, paper: 40, source: "C7: T_UNROLL 40"}
  - {key: dagger.efficientnet.stride, paper: 32, source: "C7: stride 32"}
  - {key: dagger.efficientnet.grad_clip, paper: 1.0, source: "C7: gradient clip 1.0"}
  - {key: dagger.efficientnet.camera_dropout, paper: [0.2, 0.2, 0.2], source: "P17: 20 % left, 20 % right, 20 % both off"}
  - {key: dagger.mobilenet.train_steps, paper: 300, source: "P11, P16"}
  - {key: dagger.mobilenet.batch_chunks, paper: 128, source: "P11"}
  - {key: dagger.mobilenet.learning_rate, paper: 0.0001, source: "C7"}
  - {key: dagger.mobilenet.burn_in, paper: 32, source: "C7"}
  - {key: dagger.mobilenet.unroll, paper: 40, source: "C7"}
  - {key: dagger.mobilenet.camera_dropout, paper: [0.2, 0.2, 0.2], source: "P17"}
  # Evaluation (paper §III)
  - {key: evaluation.episodes, paper: 300, source: "P20: the same 300 randomized episodes (the authors' scripts ran 500: C14)"}
  - {key: evaluation.conditions, paper: [checker, realistic, left_eye, right_eye, blind], source: "P23, P10: Table I rows"}
  - {key: evaluation.max_steps, paper: 600, source: "P21: target reached within 600 steps"}
  - {key: analysis.components, paper: 10, source: "P24: 10 principal components"}
  # Arena and robot (paper §II-C and §III; constants of the code)
  - {key: code.flynn.env.arena.GOAL_RADIUS, paper: 0.8, source: "P22: success within 0.8 m (C10 the same)"}
  - {key: code.flynn.env.arena.N_OBSTACLES, paper: 20, source: "P8: 20 cylindrical obstacles"}
  - {key: code.flynn.env.arena.OBSTACLE_RADIUS, paper: 0.4, source: "P8: obstacle radius 0.4 m"}
  - {key: code.flynn.env.arena.ARENA_HALF, paper: 7.0, source: "P8: 14 x 14 m arena"}
  - {key: code.flynn.env.arena.IMAGE_SIZE, paper: 128, source: "P9: cameras of 128 x 128 pixels"}
  - {key: code.flynn.env.arena.CAMERA_FOV_DEG, paper: 120.0, source: "P9: two 120-degree cameras"}
  - {key: code.flynn.env.arena.CONTROL_DT, paper: 0.02, source: "P21: 600 steps are 12 s, so 50 Hz control (C10 the same)"}
  - {key: code.flynn.env.arena.OBSTACLE_FRICTION, paper: 8.0, source: "C10: obstacle friction 8.0 (the paper states none)"}
