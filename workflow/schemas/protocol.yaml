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
#   code.<module>.<NAME>        a constant of the code (not configurable); also
#                               code.<module>.<Class>.<field>, a dataclass field's default
#   derived.<name>              a value computed from the code (flynn.protocol.DERIVED, each
#                               function saying how): where the paper states a consequence
#   open.<name>                 a part of the protocol the pipeline does not implement as the
#                               paper (or the authors) did; `here` says what it does instead
#                               (always a deviation)
# Values: a number matches within 1e-9 relative; lists element-wise.
# deviation: "<reason>" (any entry) marks a difference this project makes on purpose, and why.
# `flynn protocol` lists these as deliberate; the paper preset passes when every value it does
# not share with the paper has one. A deviation on a value that matches is stale, an error.
protocol:
  # Wiring (paper §II-A/B, the FlyWire data)
  - {key: connectome.source, paper: flywire, source: "P1: FlyWire FAFB v783 connectome"}
  - {key: connectome.min_synapses, paper: 5, source: "P2, D2: connections of >= 5 synapses (Codex v783 threshold on the pair total)"}
  - {key: connectome.flywire.connections_file, paper: connections_princeton.csv.gz, source: "C1, D1: the authors' edge list is connections_princeton.csv, which Codex serves as connections_princeton.csv.gz"}
  # The paper's counts of the wiring are facts of the data the preset downloads: the code holds
  # them (PAPER_V783), prepare_connectome puts its own counts beside them in stats.json
  # (paper_comparison) and stops when the connections are more than 1 % off.
  - {key: code.flynn.connectome.prepare.PAPER_V783, paper: {neurons: 139255, connections: 5342445, sparsity_percent: 99.9725, descending: 1303}, source: "P3: 139,255 neurons, 5,342,445 connections, 99.9725 % sparsity; D3: v783's 1,303 descending neurons (the paper states no count)"}
  - {key: connectome.flywire.allow_count_mismatch, paper: false, source: "P3: the counts are checked, not assumed: prepare_connectome stops when its connections are more than 1 % from P3's"}
  - {key: code.flynn.connectome.codex.CELL_TYPES_HEADER, paper: [root_id, primary_type, additional_type(s)], source: "P4: one leak rate per neuron class, the class from the dataset; C2: the class is primary_type of consolidated_cell_types, untyped neurons one more class; D1: that file's header"}
  - {key: connectome.spectral_radius, paper: 0.9, source: "C1: W rescaled to spectral radius 0.9"}
  - {key: connectome.ports.jo_type_prefixes, paper: [JO-C, JO-E], source: "P5, C3: JO-C and JO-E neurons (the authors' JO list)"}
  - {key: connectome.ports.jo_include_untyped, paper: false, source: "C3, D3: JO-C and JO-E neurons only (222 of v783's ~484 wind/gravity neurons; stats.json authors_populations compares)"}
  - {key: connectome.ports.bristle_sub_class, paper: head bristle, source: "P6: head bristle neurons signal collisions"}
  - {key: connectome.ports.bristle_types, paper: [BM_Ant, BM_Fr, BM_FrOr, BM_Or, BM_Vib], source: "C3, D3: the paper names no bristle types (P6: only 'the anterior portion of the head') and the authors' lists (37 left / 40 right) record none; these are this project's types of the anterior head after Eichler et al. 2024 Fig. 1A, matched on primary_type among v783's ~305 head bristle neurons (stats.json bristle_selection compares with C3)"}
  # SmallWorldNet (paper §II-E.2; the authors' generator)
  - {key: derived.smallworld.graph, paper: {neurons: 139255, mean_degree: 78}, source: "P18: a Watts-Strogatz graph of 139,255 nodes and average degree 78; C12: degree 78 on the fly's node count (the pipeline: N of the fly wiring, k = even round of 2E/N, 78 for P3's counts)"}
  - {key: connectome.smallworld.rewire_p, paper: 0.1, source: "C12: rewiring p = 0.1"}
  - {key: connectome.smallworld.louvain_resolution, paper: 1.0, source: "C13: python-louvain best_partition, default resolution"}
  - {key: code.flynn.connectome.smallworld.COMMUNITY_METHOD, paper: louvain, source: "P18, C13: sensory populations from Louvain communities"}
  - {key: code.flynn.connectome.smallworld.DISTANCE_NAMES, paper: [eye_left->descending, eye_right->descending, jo->descending, bristle_left->descending, bristle_right->descending, eye_left->eye_right, eye_left->jo, eye_left->bristle_left, eye_left->bristle_right, eye_right->jo, eye_right->bristle_left, eye_right->bristle_right, jo->bristle_left, jo->bristle_right, bristle_left->bristle_right], source: "P18, C13: 5 sensory -> DN means and the 10 inter-modality means, squared errors summed"}
  # RNN (paper eq. 1; the authors' model)
  - {key: models.connectome.alpha_init, paper: 0.792, source: "P4, C2: leak logits log(0.2/0.8), update rate 0.208 = 1 - retention"}
  - {key: models.connectome.alpha_min, paper: 0.0, source: "P4, C2: the authors' update rate 0.01 + 0.99 sigmoid(logit) lies in (0.01, 1), so the retention alpha = 1 - rate lies in (0, 0.99): no floor above 0", deviation: "this project bounds the retention on both sides, alpha = 0.01 + 0.98 sigmoid(logit) in (0.01, 0.99): the floor 0.01 is its own, so no leak class forgets its whole state in one step (the authors' retention can approach 0); the initial 0.792 and the ceiling 0.99 are the authors'"}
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
  - {key: dagger.beta, paper: [1.0, 0.5, 0.0, 0.0], source: "P12: mixing ratio 1.0 in the first iteration, 0.5 less per iteration from the second (1.0, 0.5, 0.0); C11: the fourth iteration's 0.0 (1.0 - 1.5 < 0) is the authors' max(0, ...), the paper does not state it"}
  - {key: dagger.noise, paper: [0.5, 0.3, 0.1, 0.0], source: "P13: noise whose average amplitude is 0.5 x the maximum wheel speed, reduced by 0.2 per iteration (0.5, 0.3, 0.1); the value is that average (draws uniform in (-2a, 2a), mean |noise| a; the authors drew (-a, a)); C11: the fourth iteration's 0.0 (0.1 - 0.2 < 0) is the authors' max(0, ...), the paper does not state it"}
  - {key: dagger.noise_hold_steps, paper: 50, source: "P13: noise for 50 consecutive steps ..."}
  - {key: dagger.noise_period_steps, paper: 60, source: "P13: ... every 60 steps"}
  - {key: dagger.unequal_budgets, paper: false, source: "P15: the baselines are trained mostly in the same way as FLYNN"}
  - {key: dagger.max_steps, paper: 600, source: "P21, C10: episodes of at most 600 steps (12 s); the env DAgger collects in has the same limit"}
  - {key: dagger.buffer_capacity, paper: 10000, source: "C6: FIFO of 10,000 chunks per category"}
  - {key: code.flynn.dagger.settings.OPTIMIZER, paper: Adam, source: "P11: Adam"}
  - {key: code.flynn.dagger.settings.LOSS, paper: MSE, source: "P11: the mean squared error between the teacher's commands and the student's (the authors' loss differs: C5)"}
  # The five behaviour categories (paper §II-D) and the rules that cut them (the authors' trainer)
  - {key: code.flynn.dagger.settings.CATEGORIES, paper: [start, pre_collision, collision, straight, turn], source: "P14: five categories: start, pre-collision, collision, straight and turn"}
  - {key: code.flynn.dagger.segment.LOOKAHEAD, paper: 5, source: "C6: straight or turn by the heading over the next 5 displacement steps"}
  - {key: code.flynn.dagger.segment.STRAIGHT_DEG, paper: 1.0, source: "C6: straight when the heading changes by less than 1 degree"}
  - {key: code.flynn.dagger.segment.COLLISION_BEFORE, paper: 100, source: "C6: collision chunks from 100 steps before ..."}
  - {key: code.flynn.dagger.segment.COLLISION_AFTER, paper: 130, source: "C6: ... to 130 steps after a collision"}
  - {key: code.flynn.dagger.segment.COLLISION_MERGE_M, paper: 1.0, source: "C6: collision points at least 1 m apart"}
  - {key: code.flynn.dagger.segment.TURN_LEAD, paper: 80, source: "C6: turn chunks start 80 steps before the turn"}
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
  - {key: dagger.smallworld.stride, paper: 50, source: "C5: stride 50, the same trainer"}
  - {key: dagger.smallworld.grad_clip, paper: 2.0, source: "C5: gradient-norm clip 2.0, the same trainer"}
  - {key: dagger.smallworld.ratios, paper: {straight: 0.2, turn: 0.25, collision: 0.2, pre_collision: 0.25, start: 0.1}, source: "C5, C6: the same trainer and sampler as FLYNN"}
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
  - {key: dagger.efficientnet.ratios, paper: {straight: 0.25, turn: 0.25, collision: 0.2, pre_collision: 0.2, start: 0.1}, source: "C7: the CNN trainer's ratios"}
  - {key: dagger.efficientnet.camera_dropout, paper: [0.2, 0.2, 0.2], source: "P17: 20 % left, 20 % right, 20 % both off"}
  - {key: dagger.mobilenet.train_steps, paper: 300, source: "P11, P16"}
  - {key: dagger.mobilenet.batch_chunks, paper: 128, source: "P11"}
  - {key: dagger.mobilenet.learning_rate, paper: 0.0001, source: "C7"}
  - {key: dagger.mobilenet.burn_in, paper: 32, source: "C7"}
  - {key: dagger.mobilenet.unroll, paper: 40, source: "C7"}
  - {key: dagger.mobilenet.stride, paper: 32, source: "C7: stride 32"}
  - {key: dagger.mobilenet.grad_clip, paper: 1.0, source: "C7: gradient clip 1.0"}
  - {key: dagger.mobilenet.ratios, paper: {straight: 0.25, turn: 0.25, collision: 0.2, pre_collision: 0.2, start: 0.1}, source: "C7: the CNN trainer's ratios"}
  - {key: dagger.mobilenet.camera_dropout, paper: [0.2, 0.2, 0.2], source: "P17"}
  # Evaluation (paper §III)
  - {key: evaluation.episodes, paper: 300, source: "P20: the same 300 randomized episodes (the authors' scripts ran 500: C14)"}
  - {key: evaluation.conditions, paper: [checker, realistic, left_eye, right_eye, blind], source: "P23, P10: Table I rows"}
  - {key: evaluation.max_steps, paper: 600, source: "P21: target reached within 600 steps"}
  - key: open.spl_optimal_length
    paper: "L* by the A* algorithm"
    here: "L* exact: the shortest path among the discs of radius 0.4 + 0.2 m (obstacle plus robot) inside the walls, a visibility graph of tangent segments and arcs, ending at the 0.8 m goal region (flynn.env.optimal_path)"
    source: "P27: SPL with L* the optimal path length calculated by A*; C17: the authors' A* (0.1 m grid, obstacles inflated to 0.5 m, minus the 0.8 m goal radius) with a heuristic in grid cells, inadmissible"
    deviation: "the optimal length is what A* approximates: the exact one needs no grid, and the authors' A*, with its inadmissible heuristic, need not find the shortest path"
  - {key: analysis.components, paper: 10, source: "P24: 10 principal components"}
  # Arena and robot (paper §II-C and §III; constants of the code)
  - {key: code.flynn.env.arena.GOAL_RADIUS, paper: 0.8, source: "P22: success within 0.8 m (C10 the same)"}
  - {key: code.flynn.env.arena.N_OBSTACLES, paper: 20, source: "P8: 20 cylindrical obstacles"}
  - {key: code.flynn.env.arena.OBSTACLE_RADIUS, paper: 0.4, source: "P8: obstacle radius 0.4 m"}
  - {key: code.flynn.env.arena.ARENA_HALF, paper: 7.0, source: "P8: 14 x 14 m arena"}
  - {key: code.flynn.env.arena.IMAGE_SIZE, paper: 128, source: "P9: cameras of 128 x 128 pixels"}
  - {key: code.flynn.env.arena.CAMERA_FOV_DEG, paper: 120.0, source: "P9: two 120-degree cameras"}
  - {key: derived.eyes.binocular_overlap_deg, paper: 10.0, source: "P9: the two fields of view overlap by 10 degrees (C10: each camera turned 55 degrees outward)"}
  - {key: code.flynn.env.sensors.GRAY_WEIGHTS, paper: [0.2989, 0.587, 0.114], source: "P9: grayscale cameras; C15: the authors' RGB to gray weights"}
  - {key: code.flynn.env.arena.CONTROL_DT, paper: 0.02, source: "P21: 600 steps are 12 s, so 50 Hz control (C10 the same)"}
  # The physics and the expert where they differ from the authors' (the paper states none of
  # these values), and the scenes
  - {key: code.flynn.env.arena.OBSTACLE_FRICTION, paper: 8.0, source: "C10: the authors' obstacles have sliding friction 8.0 (the paper states none)"}
  - key: code.flynn.env.arena.WHEEL_ACTUATION
    paper: torque
    source: "C10: the authors drive the wheels with torque motors (gear 3, control range +-2, hinge damping 0.2, armature 0.02); P25: the controller's velocities become differential wheel speeds"
  - key: derived.expert.parts
    paper: {planner: VFH*, follower: PID}
    source: "P25: paths planned with VFH*, a PID controller turns them into linear and turning velocities (C16: the authors' follower has no active PID; this follower's integral gain is 0)"
  - {key: code.flynn.expert.vfh_star.VFHConfig.safety_margin, paper: 0.1, source: "C16: the authors' training teacher: safety margin 0.1 m (enlarged radius 0.2 + 0.1 + 0.4 m; the paper states none)"}
  - {key: code.flynn.expert.recovery.RecoveryConfig.back_steps, paper: 45, source: "C16: the authors' recovery backs up for 45 steps (40 + 5); P26: the paper's recovery backs up, turns and moves forward"}
  - {key: code.flynn.expert.recovery.RecoveryConfig.turn_steps, paper: 0, source: "C16: the authors' turn phase is never reached: no turning steps; P26: the paper's recovery turns after backing up", deviation: "12 steps turning on the spot after the back-up (and the back-up steering away from the contact), the turn of the paper's recovery (P26) that the authors' code never reaches"}
  - key: open.realistic_scene
    paper: "photos: grassland floor, clear sky, concrete walls and obstacles"
    here: "scikit-image photos (CC0): grass.png on the floor, gravel.png on walls and obstacles; MuJoCo's builtin gradient skybox (blue to white)"
    source: "P10: the OOD scene's textures; C18: the authors' realistic scene file and its photos are not published; D5: the openly licensed textures at hand"
    deviation: "the authors' photos are not published and no package ships a photo of concrete or of a sky: gravel is the closest to concrete, a gradient stands for the clear sky"
  - key: open.checkerboard_sky
    paper: "unknown: the authors' checkerboard scene, as published, lists floor, wall and obstacle textures and no skybox"
    here: "no skybox (MuJoCo's plain background)"
    source: "P8: checkerboard floor, walls and obstacles (the paper says nothing of a sky); C18: the authors' checkerboard scene"
    deviation: "what the authors' checkerboard scene shows above the walls is not known; none is drawn here"
