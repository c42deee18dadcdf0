# The paper's protocol: every value that the paper (Wang & Chen) fixes, or, where it is silent,
# the authors' published code, each with its source. A source names the entries of
# docs/sources.md it rests on (P = the paper, C = the authors' code, D = the FlyWire data;
# P11 = docs/sources.md#p11), and a paper entry wherever the paper states the value.
# `flynn protocol` compares a resolved configuration with it.
#
# Keys name resolved values (flynn.protocol.effective_values):
#   a.b.c                       a key of the resolved config (config.yaml + overlays)
#   dagger.<model>.<field>      the DAgger setting that model trains with, after the per-family
#                               sections (dagger.wired / dagger.vision) are applied
#   code.<module>.<NAME>        a constant of the code (not configurable); also
#                               code.<module>.<Class>.<field>, a dataclass field's default
#   derived.<name>              a value computed from the code (flynn.protocol.DERIVED, each
#                               function saying how): where the paper states a consequence
#   open.<name>                 a part of the protocol the pipeline does not implement as the
#                               paper (or the authors) did; `here` says what it does instead
#                               (always a deviation)
# basis (every entry) says where the value comes from, and the source cites that first:
#   paper     the paper states it (a P entry)
#   authors   the paper is silent; the authors' code or the FlyWire data fixes it (C, D)
#   beyond    a setting of this project beyond the paper (its controls and checks); the
#             source begins "beyond the paper" and the paper column is this project's contract
# `flynn protocol` counts each basis apart (same / deliberate / deviates).
# Values: a number matches within 1e-9 relative; lists element-wise.
# deviation: "<reason>" (any entry) marks a difference this project makes on purpose, and why.
# `flynn protocol` lists these as deliberate; the paper preset passes when every value it does
# not share with the paper has one. A deviation on a value that matches is stale, an error.
protocol:
  # Wiring (paper §II-A/B, the FlyWire data)
  - {key: connectome.source, basis: paper, paper: flywire, source: "P1: FlyWire FAFB v783 connectome"}
  - {key: connectome.min_synapses, basis: paper, paper: 5, source: "P2, D2: connections of >= 5 synapses (Codex v783 threshold on the pair total)"}
  - {key: connectome.flywire.connections_file, basis: authors, paper: connections_princeton.csv.gz, source: "C1, D1: the authors' edge list is connections_princeton.csv, which Codex serves as connections_princeton.csv.gz"}
  # The paper's counts of the wiring are facts of the data the preset downloads: the code holds
  # them (PAPER_V783), prepare_connectome puts its own counts beside them in stats.json
  # (paper_comparison) and stops when the connections are more than 1 % off.
  - {key: code.flynn.connectome.prepare.PAPER_V783, basis: paper, paper: {neurons: 139255, connections: 5342445, sparsity_percent: 99.9725, descending: 1303}, source: "P3: 139,255 neurons, 5,342,445 connections, 99.9725 % sparsity; D3: v783's 1,303 descending neurons (the paper states no count)"}
  - {key: connectome.flywire.allow_count_mismatch, basis: beyond, paper: false, source: "beyond the paper: this project checks the download against the paper's counts (P3) rather than assuming them: prepare_connectome stops when its connections are more than 1 % off"}
  - {key: code.flynn.connectome.codex.CELL_TYPES_HEADER, basis: authors, paper: [root_id, primary_type, additional_type(s)], source: "C2, D1: the class is primary_type of consolidated_cell_types (that file's header), untyped neurons one more class; P4: one leak rate per neuron class"}
  - {key: connectome.spectral_radius, basis: authors, paper: 0.9, source: "C1: W rescaled to spectral radius 0.9"}
  - {key: connectome.ports.jo_type_prefixes, basis: authors, paper: [JO-C, JO-E], source: "C3: JO-C and JO-E neurons (the authors' JO list; P5 names the JO neurons, not their types)"}
  - {key: connectome.ports.jo_include_untyped, basis: authors, paper: false, source: "C3, D3: JO-C and JO-E neurons only (222 of v783's ~484 wind/gravity neurons; stats.json authors_populations compares)"}
  - {key: connectome.ports.bristle_sub_class, basis: paper, paper: head bristle, source: "P6: head bristle neurons signal collisions"}
  - key: open.bristle_types
    basis: paper
    paper: "head bristle neurons of the anterior head; no cell types named"
    here: "the head bristle neurons whose primary_type is BM_Ant, BM_Fr, BM_FrOr, BM_Or or BM_Vib (connectome.ports.bristle_types, the schema's default)"
    source: "P6: collisions drive the head bristle neurons of the anterior head; C3, D3: the authors' lists (37 left, 40 right) record no types, and how they were made is not published"
    deviation: "neither the paper nor the authors' lists name the types, so the choice is this project's: the bristle mechanosensory types of the anterior head (antenna, frons, fronto-orbital, orbital, vibrissae) after Eichler et al. 2024 Fig. 1A, matched on primary_type among v783's ~305 head bristle neurons (stats.json bristle_selection compares the counts with the authors' lists)"
  # SmallWorldNet (paper §II-E.2; the authors' generator)
  - {key: derived.smallworld.graph, basis: paper, paper: {neurons: 139255, mean_degree: 78}, source: "P18: a Watts-Strogatz graph of 139,255 nodes and average degree 78; C12: degree 78 on the fly's node count (the pipeline: N of the fly wiring, k = even round of 2E/N, 78 for P3's counts)"}
  - {key: connectome.smallworld.rewire_p, basis: authors, paper: 0.1, source: "C12: rewiring p = 0.1"}
  - {key: connectome.smallworld.louvain_resolution, basis: authors, paper: 1.0, source: "C13: python-louvain best_partition, default resolution"}
  - {key: code.flynn.connectome.smallworld.COMMUNITY_METHOD, basis: paper, paper: louvain, source: "P18, C13: sensory populations from Louvain communities"}
  - {key: code.flynn.connectome.smallworld.DISTANCE_NAMES, basis: paper, paper: [eye_left->descending, eye_right->descending, jo->descending, bristle_left->descending, bristle_right->descending, eye_left->eye_right, eye_left->jo, eye_left->bristle_left, eye_left->bristle_right, eye_right->jo, eye_right->bristle_left, eye_right->bristle_right, jo->bristle_left, jo->bristle_right, bristle_left->bristle_right], source: "P18, C13: 5 sensory -> DN means and the 10 inter-modality means, squared errors summed"}
  # RNN (paper eq. 1; the authors' model)
  - {key: models.wired.alpha_init, basis: authors, paper: 0.792, source: "C2: leak logits log(0.2/0.8), update rate 0.208 = 1 - retention (P4: the leak is trained, its start not stated)"}
  - {key: models.wired.alpha_min, basis: authors, paper: 0.0, source: "C2: the authors' update rate 0.01 + 0.99 sigmoid(logit) lies in (0.01, 1), so the retention alpha = 1 - rate lies in (0, 0.99): no floor above 0 (alpha = 0.99 sigmoid(-logit), the parameterisation with alpha_min 0)"}
  - {key: models.wired.alpha_max, basis: authors, paper: 0.99, source: "C2: update rate at least 0.01, so retention at most 0.99"}
  - {key: models.wired.wind_hidden, basis: authors, paper: 128, source: "C4: wind MLP 2 -> 128 -> n_JO (P5: a small MLP)"}
  - {key: models.wired.readout_hidden, basis: authors, paper: [128, 64], source: "C4: readout N_DN -> 128 -> 64 -> 2 (P7: a small MLP)"}
  # CNN baselines (paper §II-E.1; the authors' vision agent)
  - {key: models.vision.image_side, basis: paper, paper: 30, source: "P16: images down-sampled to 30 x 30 pixels"}
  - {key: models.vision.gru_hidden, basis: authors, paper: 256, source: "C8: GRU(256)"}
  - {key: models.vision.pretrained, basis: authors, paper: imagenet, source: "C8: torchvision DEFAULT (ImageNet) weights, stem re-initialised"}
  # DAgger (paper §II-D; the authors' trainers)
  - {key: dagger.iterations, basis: paper, paper: 4, source: "P11: four training iterations"}
  - {key: dagger.episodes_per_iteration, basis: paper, paper: 500, source: "P11: 500 new episodes per iteration"}
  - {key: dagger.beta, basis: paper, paper: [1.0, 0.5, 0.0, 0.0], source: "P12: mixing ratio 1.0 in the first iteration, 0.5 less per iteration from the second (1.0, 0.5, 0.0); C11: the fourth iteration's 0.0 (1.0 - 1.5 < 0) is the authors' max(0, ...), the paper does not state it"}
  - {key: dagger.noise, basis: paper, paper: [0.5, 0.3, 0.1, 0.0], source: "P13: noise whose average amplitude is 0.5 x the maximum wheel speed, reduced by 0.2 per iteration (0.5, 0.3, 0.1); the value is that average (draws uniform in (-2a, 2a), mean |noise| a; the authors drew (-a, a)); the maximum wheel speed is the command 1.0 (1.25 m/s here) and a draw is added to the right wheel and taken from the left (a turn), so each wheel is off by a on average; in the authors' code a draw is their steering angle, of which half (turn = 0.5 x angle) reaches each wheel, a mean offset of a / 4 of their command 1.0 (about 1.8 m/s), the alternative reading; C11: the fourth iteration's 0.0 (0.1 - 0.2 < 0) is the authors' max(0, ...), the paper does not state it"}
  - {key: dagger.noise_hold_steps, basis: paper, paper: 50, source: "P13: noise for 50 consecutive steps ..."}
  - {key: dagger.noise_period_steps, basis: paper, paper: 60, source: "P13: ... every 60 steps"}
  - {key: dagger.unequal_budgets, basis: paper, paper: false, source: "P15: the baselines are trained mostly in the same way as FLYNN"}
  - {key: dagger.max_steps, basis: authors, paper: 600, source: "C10: the env DAgger collects in ends episodes at 600 steps (12 s), the limit P21 states for the evaluation"}
  - {key: dagger.buffer_capacity, basis: authors, paper: 10000, source: "C6: FIFO of 10,000 chunks per category"}
  - {key: code.flynn.dagger.settings.OPTIMIZER, basis: paper, paper: Adam, source: "P11: Adam"}
  - {key: code.flynn.dagger.settings.LOSS, basis: paper, paper: MSE, source: "P11: the mean squared error between the teacher's commands and the student's (the authors' loss differs: C5)"}
  # The five behaviour categories (paper §II-D) and the rules that cut them (the authors' trainer)
  - {key: code.flynn.dagger.settings.CATEGORIES, basis: paper, paper: [start, pre_collision, collision, straight, turn], source: "P14: five categories: start, pre-collision, collision, straight and turn"}
  - {key: code.flynn.dagger.segment.LOOKAHEAD, basis: authors, paper: 5, source: "C6: straight or turn by the heading over the next 5 displacement steps"}
  - {key: code.flynn.dagger.segment.STRAIGHT_DEG, basis: authors, paper: 1.0, source: "C6: straight when the heading changes by less than 1 degree"}
  - {key: code.flynn.dagger.segment.COLLISION_BEFORE, basis: authors, paper: 100, source: "C6: collision chunks from 100 steps before ..."}
  - {key: code.flynn.dagger.segment.COLLISION_AFTER, basis: authors, paper: 130, source: "C6: ... to 130 steps after a collision"}
  - {key: code.flynn.dagger.segment.COLLISION_MERGE_M, basis: authors, paper: 1.0, source: "C6: collision points at least 1 m apart"}
  - {key: code.flynn.dagger.segment.TURN_LEAD, basis: authors, paper: 80, source: "C6: turn chunks start 80 steps before the turn"}
  - {key: dagger.accumulation, basis: authors, paper: 2, source: "C5: 128 chunks per step (P11) = batch 64 x accumulation 2"}
  - {key: dagger.flynn.train_steps, basis: paper, paper: 300, source: "P11: 300 training steps per iteration"}
  - {key: dagger.flynn.batch_chunks, basis: paper, paper: 128, source: "P11: each step of 128 batches"}
  - {key: dagger.flynn.learning_rate, basis: authors, paper: 0.0003, source: "C5: shared_config.LR 3e-4 (the paper states none)"}
  - {key: dagger.flynn.burn_in, basis: authors, paper: 50, source: "C5: T_BURN 50"}
  - {key: dagger.flynn.unroll, basis: authors, paper: 80, source: "C5: T_UNROLL 80"}
  - {key: dagger.flynn.stride, basis: authors, paper: 50, source: "C5: stride 50"}
  - {key: dagger.flynn.grad_clip, basis: authors, paper: 2.0, source: "C5: gradient-norm clip 2.0"}
  - {key: dagger.flynn.ratios, basis: authors, paper: {straight: 0.2, turn: 0.25, collision: 0.2, pre_collision: 0.25, start: 0.1}, source: "C6: FLYNN ratios (P14: the categories are sampled in controlled proportions)"}
  - {key: dagger.flynn.camera_dropout, basis: paper, paper: [0.0, 0.0, 0.0], source: "P19: FLYNN is trained without camera dropout"}
  - {key: dagger.smallworld.train_steps, basis: paper, paper: 300, source: "P11, P15: same DAgger framework"}
  - {key: dagger.smallworld.batch_chunks, basis: paper, paper: 128, source: "P11, P15"}
  - {key: dagger.smallworld.learning_rate, basis: authors, paper: 0.0003, source: "C5: the same trainer as FLYNN"}
  - {key: dagger.smallworld.burn_in, basis: authors, paper: 50, source: "C5"}
  - {key: dagger.smallworld.unroll, basis: authors, paper: 80, source: "C5"}
  - {key: dagger.smallworld.stride, basis: authors, paper: 50, source: "C5: stride 50, the same trainer"}
  - {key: dagger.smallworld.grad_clip, basis: authors, paper: 2.0, source: "C5: gradient-norm clip 2.0, the same trainer"}
  - {key: dagger.smallworld.ratios, basis: authors, paper: {straight: 0.2, turn: 0.25, collision: 0.2, pre_collision: 0.25, start: 0.1}, source: "C5, C6: the same trainer and sampler as FLYNN"}
  - {key: dagger.smallworld.camera_dropout, basis: paper, paper: [0.0, 0.0, 0.0], source: "P19: without camera dropout"}
  # The rewired fly wiring is a control beyond the paper: the fly's graph with its pairings
  # shuffled and every neuron's degrees kept, so that FLYNN against it tells the specific wiring
  # from the degree sequence. For that it must train exactly as FLYNN.
  - {key: connectome.rewired.swaps_per_edge, basis: beyond, paper: 10, source: "beyond the paper: 10 x E degree-preserving swaps, so that only the pairings differ from the fly's"}
  - {key: dagger.rewired.train_steps, basis: beyond, paper: 300, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.batch_chunks, basis: beyond, paper: 128, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.learning_rate, basis: beyond, paper: 0.0003, source: "beyond the paper: trained as FLYNN (C5)"}
  - {key: dagger.rewired.burn_in, basis: beyond, paper: 50, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.unroll, basis: beyond, paper: 80, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.stride, basis: beyond, paper: 50, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.grad_clip, basis: beyond, paper: 2.0, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.ratios, basis: beyond, paper: {straight: 0.2, turn: 0.25, collision: 0.2, pre_collision: 0.25, start: 0.1}, source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.rewired.camera_dropout, basis: beyond, paper: [0.0, 0.0, 0.0], source: "beyond the paper: trained as FLYNN"}
  - {key: dagger.efficientnet.train_steps, basis: paper, paper: 300, source: "P11, P16: same DAgger framework; C7: 4 x 500 x 300"}
  - {key: dagger.efficientnet.batch_chunks, basis: paper, paper: 128, source: "P11; C7: batch 64 x accumulation 2"}
  - {key: dagger.efficientnet.learning_rate, basis: authors, paper: 0.0001, source: "C7: LR 1e-4 (the paper states none)"}
  - {key: dagger.efficientnet.burn_in, basis: authors, paper: 32, source: "C7: T_BURN 32"}
  - {key: dagger.efficientnet.unroll, basis: authors, paper: 40, source: "C7: T_UNROLL 40"}
  - {key: dagger.efficientnet.stride, basis: authors, paper: 32, source: "C7: stride 32"}
  - {key: dagger.efficientnet.grad_clip, basis: authors, paper: 1.0, source: "C7: gradient clip 1.0"}
  - {key: dagger.efficientnet.ratios, basis: authors, paper: {straight: 0.25, turn: 0.25, collision: 0.2, pre_collision: 0.2, start: 0.1}, source: "C7: the CNN trainer's ratios"}
  - {key: dagger.efficientnet.camera_dropout, basis: paper, paper: [0.2, 0.2, 0.2], source: "P17: 20 % left, 20 % right, 20 % both off"}
  - {key: dagger.mobilenet.train_steps, basis: paper, paper: 300, source: "P11, P16"}
  - {key: dagger.mobilenet.batch_chunks, basis: paper, paper: 128, source: "P11"}
  - {key: dagger.mobilenet.learning_rate, basis: authors, paper: 0.0001, source: "C7"}
  - {key: dagger.mobilenet.burn_in, basis: authors, paper: 32, source: "C7"}
  - {key: dagger.mobilenet.unroll, basis: authors, paper: 40, source: "C7"}
  - {key: dagger.mobilenet.stride, basis: authors, paper: 32, source: "C7: stride 32"}
  - {key: dagger.mobilenet.grad_clip, basis: authors, paper: 1.0, source: "C7: gradient clip 1.0"}
  - {key: dagger.mobilenet.ratios, basis: authors, paper: {straight: 0.25, turn: 0.25, collision: 0.2, pre_collision: 0.2, start: 0.1}, source: "C7: the CNN trainer's ratios"}
  - {key: dagger.mobilenet.camera_dropout, basis: paper, paper: [0.2, 0.2, 0.2], source: "P17"}
  # The no-dropout CNNs: their other values are their base model's entries (flynn.protocol).
  - {key: dagger.efficientnet-nodrop.camera_dropout, basis: paper, paper: [0.0, 0.0, 0.0], source: "P28: EfficientNet trained without dropout"}
  - {key: dagger.mobilenet-nodrop.camera_dropout, basis: paper, paper: [0.0, 0.0, 0.0], source: "P28: MobileNet trained without dropout"}
  # Evaluation (paper §III)
  - {key: evaluation.episodes, basis: paper, paper: 300, source: "P20: the same 300 randomized episodes (the authors' scripts ran 500: C14)"}
  - {key: evaluation.conditions, basis: paper, paper: [checker, realistic, left_eye, right_eye, blind], source: "P23, P10: Table I rows"}
  - {key: evaluation.max_steps, basis: paper, paper: 600, source: "P21: target reached within 600 steps"}
  - key: open.spl_optimal_length
    basis: paper
    paper: "L* by the A* algorithm"
    here: "L* exact: the shortest path among the discs of radius 0.4 + 0.2 m (obstacle plus robot) inside the walls, a visibility graph of tangent segments and arcs, ending at the 0.8 m goal region (flynn.env.optimal_path)"
    source: "P27: SPL with L* the optimal path length calculated by A*; C17: the authors' A* (0.1 m grid, obstacles inflated to 0.5 m, minus the 0.8 m goal radius) with a heuristic in grid cells, inadmissible"
    deviation: "the optimal length is what A* approximates: the exact one needs no grid, and the authors' A*, with its inadmissible heuristic, need not find the shortest path; it also inflates the obstacles by the robot's 0.2 m (0.6 m against the authors' 0.5 m), so table1.csv carries SPL with the authors' recipe too (spl_authors, flynn.env.grid_path), which compares like with like with the paper's SPL values"
  - {key: analysis.components, basis: paper, paper: 10, source: "P24: 10 principal components"}
  # Arena and robot (paper §II-C and §III; constants of the code)
  - {key: code.flynn.env.arena.GOAL_RADIUS, basis: paper, paper: 0.8, source: "P22: success within 0.8 m (C10 the same)"}
  - {key: code.flynn.env.arena.N_OBSTACLES, basis: paper, paper: 20, source: "P8: 20 cylindrical obstacles"}
  - {key: code.flynn.env.arena.OBSTACLE_RADIUS, basis: paper, paper: 0.4, source: "P8: obstacle radius 0.4 m"}
  - {key: code.flynn.env.arena.ARENA_HALF, basis: paper, paper: 7.0, source: "P8: 14 x 14 m arena"}
  - {key: code.flynn.env.arena.IMAGE_SIZE, basis: paper, paper: 128, source: "P9: cameras of 128 x 128 pixels"}
  - {key: code.flynn.env.arena.CAMERA_FOV_DEG, basis: paper, paper: 120.0, source: "P9: two 120-degree cameras"}
  - {key: derived.eyes.binocular_overlap_deg, basis: paper, paper: 10.0, source: "P9: the two fields of view overlap by 10 degrees (C10: each camera turned 55 degrees outward)"}
  - {key: code.flynn.env.sensors.GRAY_WEIGHTS, basis: paper, paper: [0.2989, 0.587, 0.114], source: "P9: grayscale cameras; C15: the authors' RGB to gray weights"}
  - {key: code.flynn.env.arena.CONTROL_DT, basis: paper, paper: 0.02, source: "P21: 600 steps are 12 s, so 50 Hz control (C10 the same)"}
  # The physics and the expert where they differ from the authors' (the paper states none of
  # these values), and the scenes
  - {key: code.flynn.env.arena.OBSTACLE_FRICTION, basis: authors, paper: 8.0, source: "C10: the authors' obstacles have sliding friction 8.0 (the paper states none)"}
  - key: code.flynn.env.arena.WHEEL_ACTUATION
    basis: authors
    paper: torque
    source: "C10: the authors drive the wheels with torque motors (gear 3, control range +-2, hinge damping 0.2, armature 0.02); P25: the controller's velocities become differential wheel speeds"
  - key: derived.expert.parts
    basis: paper
    paper: {planner: VFH*, follower: PID}
    source: "P25: paths planned with VFH*, a PID controller turns them into linear and turning velocities (C16: the authors' follower has no active PID; this follower's integral gain is 0)"
  - {key: code.flynn.env.arena.TORQUE_CTRL_PER_COMMAND, basis: authors, paper: 2.0, source: "C10: the torque motors' control is the normalised command x 2 (control range +-2), so the authors' command 1.0 drives the robot at about 1.8 m/s and their cruise 0.7 at 1.25 m/s", deviation: "the control per unit command is 1.389 (the hinge damping x the wheel's angular speed at 1.25 m/s / the gear), so that the command 1.0 is 1.25 m/s under both actuations (arena.command_to_ctrl) and the expert's commands, the labels and the policies' outputs keep one meaning; the top speed is 1.25 m/s, the authors' cruise speed, against their 1.8 m/s"}
  - {key: code.flynn.env.arena.WHEEL_OFFSET, basis: authors, paper: [-0.05, 0.18, -0.05], source: "C10: the wheels (radius 0.06 m) sit at (-0.05, +-0.18, -0.05) in the body frame", deviation: "the axle sits under the body's centre (x = 0): 5 cm behind it, the wheels' torque rocked the body between the casters"}
  - key: open.robot_contacts
    basis: authors
    paper: "cylinder wheels; one front swivel caster wheel (radius 0.04 m)"
    here: "each wheel touches the floor through a sphere of its radius (drawn as a cylinder) that touches only the floor; frictionless front and rear ball casters (radius 0.055 m)"
    source: "C10: the authors' robot rolls on two cylinder wheels and a front swivel caster"
    deviation: "a sphere gives one clean contact point (a cylinder-plane contact jittered under full torque) and touching only the floor keeps a spinning wheel from climbing an obstacle (measured: 60 degrees of tilt in a validation episode); the rear ball stops the wheels' torque reaction from tipping the body onto its edge"
  - {key: evaluation.collision_merge_steps, basis: authors, paper: 10, source: "C17: collisions are the steps with the contact flag set, merged into one event when fewer than 10 steps apart"}
  - key: open.smallworld_weights
    basis: authors
    paper: "each edge's weight drawn from U(0, 1), then the spectral-radius scaling"
    here: "each edge's synapse count drawn from the fly's counts, adjusted to the fly's total, then the same spectral-radius scaling (flynn.connectome.smallworld.resample_counts)"
    source: "C12: the authors' SmallWorldNet edges get weights from U(0, 1); the paper states none (P18)"
    deviation: "SmallWorldNet is to differ from the fly in its wiring alone: with the fly's own weight distribution (heavy-tailed synapse counts) a difference in Table 1 cannot come from U(0, 1) weights instead; the alternative is the authors' uniform weights"
  - key: open.follower
    basis: authors
    paper: "a constant 1.25 m/s (their command 0.7) towards the first VFH* waypoint, steering by the bearing error plus a Stanley cross-track term; the PID gains commented out"
    here: "a PID on the heading error (kp 1.2, ki 0, kd 0.06 s, the turn within +-1), at 1.25 m/s x max(0, cos error), so it turns on the spot beyond 90 degrees (flynn.expert.follower)"
    source: "C16: the authors' follower drives at a constant speed towards the first VFH* waypoint with a Stanley-style term, no PID term acting; P25 names a PID controller"
    deviation: "a PID controller, as the paper describes (P25), its speed falling with the heading error; with it the expert reaches 299 of 300 layouts without a contact (docs/arena.md); the authors' constant-speed follower was not run here"
  - key: open.vfh_look_ahead
    basis: authors
    paper: "valleys wider than 5 sectors give their edges shifted min(width / 2, 2) inward; walls block within the 3 m window; A* edge cost 0.6 + 0.1 (10 |target| + 4 |yaw| + 10 |parent| + 15 |previous|) from a smoothed heading (EMA 0.3, at most 5 degrees a call)"
    here: "valleys wider than 8 sectors give their edges shifted min(width / 2, 3) inward; walls block within 0.8 m; A* edge cost 0.6 + 0.6 |target| + 0.3 |yaw|, the first edge also 0.5 |previous plan's heading|, from the robot's yaw; straight to the goal when that segment is clear (flynn.expert.vfh_star.VFHConfig)"
    source: "C16: the authors' VFH*: 2-degree sectors, a 3 m window, 0.6 m steps, depth 5, at most 300 expansions and 5 candidates a node (the same here), and their valley, wall and cost rules"
    deviation: "this project's valley, wall and cost rules, with which the expert reaches 299 of 300 layouts without a contact (flynn expert-eval, docs/arena.md); the authors' rules were not run here"
  - {key: code.flynn.expert.vfh_star.VFHConfig.safety_margin, basis: authors, paper: 0.1, source: "C16: the authors' training teacher: safety margin 0.1 m (enlarged radius 0.2 + 0.1 + 0.4 m; the paper states none)"}
  - {key: derived.expert.recovery, basis: authors, paper: {back_steps: 45, speed: 0.35, turn: 0.05, turn_steps: 0}, source: "C16: on the rising edge of a contact the authors' teacher backs up for 45 steps (40 + 5) at (v, angle) = (-0.35, +-0.1), each wheel v -+ 0.05, turning away from the contact, and never reaches its turn phase; then VFH* plans again (P26 describes the trained FLYNN's recovery, not the teacher's)"}
  - key: open.realistic_scene
    basis: paper
    paper: "photos: grassland floor, clear sky, concrete walls and obstacles"
    here: "scikit-image photos (CC0): grass.png on the floor, gravel.png on walls and obstacles, each obstacle's gravel tinted by the episode's random colour (the per-episode colours of the authors' checker obstacles); MuJoCo's builtin gradient skybox (blue to white)"
    source: "P10: the OOD scene's textures; C18: the authors' realistic scene file and its photos are not published; D5: the openly licensed textures at hand"
    deviation: "the authors' photos are not published and no package ships a photo of concrete or of a sky: gravel is the closest to concrete, a gradient stands for the clear sky"
  - {key: derived.scene.checker_skybox, basis: authors, paper: false, source: "C18: the authors' checkerboard scene lists floor, wall and obstacle textures and no skybox; none is drawn here either (MuJoCo's plain background)"}
