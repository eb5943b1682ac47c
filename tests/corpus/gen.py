"""Writes the bad-input corpus (run once; the files are committed). Each file's first line,
`# key: NAME` or `# key: -`, names the key whose line the error must point at (- : only the
file); a world's optional second line, `# commands: ...`, limits the commands that must refuse
it (default: render with a map, plan, and eval); `# unlocated: ...` names commands whose
refusal is about an option's cost (a map too big), not a place in the file. tests/suite/robust_corpus.rs runs every file through the binary: exit 2, the file named,
no panic, no abort."""
import os
here = os.path.dirname(os.path.abspath(__file__))

CONFIG = '''name = "corpus"

[env]
world = "obstacles"
reward = "simple"
width = 80
height = 64

[agent]
algo = "rainbow"
buffer = 20000
threads = 1

[train]
env_steps = 1000
'''

def setkey(text, table, key, value):
    """Sets key = value in [table] (replacing it if present, else appending to the table)."""
    lines = text.split('\n')
    start = lines.index(f'[{table}]')
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith('[')), len(lines))
    for i in range(start + 1, end):
        if lines[i].split('=')[0].strip() == key:
            if value is None:
                del lines[i]
            else:
                lines[i] = f'{key} = {value}'
            return '\n'.join(lines)
    if value is not None:
        j = end
        while j > start + 1 and lines[j - 1] == '':
            j -= 1
        lines.insert(j, f'{key} = {value}')
    return '\n'.join(lines)

configs = {
    'buffer_terabytes': ('agent', 'buffer', '4000000000'),
    'buffer_beyond_u32': ('agent', 'buffer', '5000000000'),
    'buffer_negative': ('agent', 'buffer', '-1'),
    'threads_100000': ('agent', 'threads', '100000'),
    'threads_zero': ('agent', 'threads', '0'),
    'lr_beyond_f32': ('agent', 'lr', '1e39'),
    'lr_nan': ('agent', 'lr', 'nan'),
    'lr_string': ('agent', 'lr', '"fast"'),
    'gamma_above_one': ('agent', 'gamma', '1.5'),
    'tau_zero': ('agent', 'tau', '0.0'),
    'atoms_one': ('agent', 'atoms', '1'),
    'support_reversed': ('agent', 'v_min', '10.0'),
    'batch_zero': ('agent', 'batch', '0'),
    'batch_above_buffer': ('agent', 'batch', '30000'),
    'n_step_zero': ('agent', 'n_step', '0'),
    'epsilon_on_rainbow': ('agent', 'epsilon_min', '0.05'),
    'sigma0_on_d3qn': None,  # written below
    'epsilon_above_one': None,  # written below
    'learn_every_zero': ('agent', 'learn_every', '0'),
    'grad_clip_negative': ('agent', 'grad_clip_norm', '-1.0'),
    'per_alpha_inf': ('agent', 'per_alpha', 'inf'),
    'per_beta_steps_zero': ('agent', 'per_beta_steps', '0'),
    'mirror_prob_above_one': ('agent', 'mirror_prob', '1.5'),
    'algo_unknown': ('agent', 'algo', '"ppo"'),
    'agent_unknown_key': ('agent', 'learning_rate', '0.001'),
    'width_below_network': ('env', 'width', '20'),
    'width_string': ('env', 'width', '"eighty"'),
    'width_float': ('env', 'width', '80.5'),
    'width_huge': ('env', 'width', '100000'),
    'frame_stack_zero': ('env', 'frame_stack', '0'),
    'frame_stack_100': ('env', 'frame_stack', '100'),
    'actions_empty': ('env', 'actions', '[]'),
    'actions_too_fast': ('env', 'actions', '[[5.0, 0.0]]'),
    'actions_ragged': ('env', 'actions', '[[0.2]]'),
    'turn_penalty_negative': ('env', 'turn_penalty', '-1.0'),
    'collision_reward_positive': ('env', 'collision_reward', '10.0'),
    'proximity_penalty_negative': ('env', 'proximity_penalty', '-0.5'),
    'proximity_margin_zero': ('env', 'proximity_margin_m', '0.0'),
    'range_sectors_scale_zero': ('env', 'range_sectors_scale', '0.0'),
    'substeps_one': ('env', 'substeps', '1'),
    'collision_arc_zero': ('env', 'collision_arc_deg', '0.0'),
    'depth_far_below_near': ('env', 'depth_far_m', '0.01'),
    'world_nowhere': ('env', 'world', '"nowhere"'),
    'reward_needs_goals': ('env', 'reward', '"negative"'),
    'reward_unknown': ('env', 'reward', '"fast"'),
    'renderer_unknown': ('env', 'renderer', '"vulkan"'),
    'start_sampling_unknown': ('env', 'start_sampling', '"anywhere"'),
    'start_clearance_negative': ('env', 'start_clearance_m', '-0.1'),
    'env_unknown_key': ('env', 'widht', '80'),
    'episodes_zero': ('train', 'episodes', '0'),
    'env_steps_zero': ('train', 'env_steps', '0'),
    'eval_world_nowhere': ('train', 'eval_world', '"nowhere"'),
    'eval_world_without_goals': None,  # written below
    'rolling_window_zero': ('train', 'rolling_window', '0'),
    'log_every_negative': ('train', 'log_every_s', '-1.0'),
    'diagnostics_every_zero': ('train', 'diagnostics_every', '0'),
    'eval_episodes_zero': ('train', 'eval_episodes', '0'),
    'seed_negative': ('train', 'seed', '-3'),
}
out = {}
for name, spec in configs.items():
    if spec is None:
        continue
    table, key, value = spec
    out[name] = (key, setkey(CONFIG, table, key, value))
# Cases that are not one key.
t = setkey(setkey(CONFIG, 'env', 'world', '"navigation"'), 'env', 'reward', '"negative"')
out['eval_world_without_goals'] = ('eval_world', setkey(t, 'train', 'eval_world', '"obstacles_eval"'))
out['start_clearance_no_room'] = ('start_clearance_m', setkey(setkey(CONFIG, 'env', 'start_sampling', '"free"'), 'env', 'start_clearance_m', '2.0'))
out['mirror_lopsided_actions'] = ('actions', setkey(setkey(CONFIG, 'agent', 'mirror_prob', '0.5'), 'env', 'actions', '[[0.2, 0.5], [0.2, 0.0]]'))
out['image_too_big'] = ('width', setkey(setkey(CONFIG, 'env', 'width', '4096'), 'env', 'height', '4096'))
d3qn = setkey(CONFIG, 'agent', 'algo', '"d3qn"')
out['epsilon_above_one'] = ('epsilon_start', setkey(d3qn, 'agent', 'epsilon_start', '2.0'))
out['sigma0_on_d3qn'] = ('sigma0', setkey(d3qn, 'agent', 'sigma0', '1.0'))
out['epsilon_min_zero'] = ('epsilon_min', setkey(setkey(d3qn, 'agent', 'epsilon_start', '0.0'), 'agent', 'epsilon_min', '0.0'))
out['ensemble_zero'] = ('ensemble', setkey(CONFIG, 'agent', 'ensemble', '0'))
out['no_budget'] = ('-', setkey(CONFIG, 'train', 'env_steps', None))
out['no_agent_table'] = ('-', CONFIG.replace('[agent]\nalgo = "rainbow"\nbuffer = 20000\nthreads = 1\n', ''))
out['no_algo'] = ('-', setkey(CONFIG, 'agent', 'algo', None))
out['duplicate_key'] = ('-', CONFIG.replace('height = 64', 'height = 64\nheight = 32'))
out['name_empty'] = ('name', CONFIG.replace('name = "corpus"', 'name = ""'))
out['unknown_table'] = ('-', CONFIG + '\n[learner]\nlr = 0.1\n')
out['not_toml'] = ('-', 'this is not [ a config\n\x01\x02\n')
out['empty_file'] = ('-', '')
for name, (key, text) in out.items():
    with open(os.path.join(here, 'configs', name + '.toml'), 'w') as f:
        f.write(f'# key: {key}\n' + text)

WORLD = '''name = "corpus"
starts = [
    [-1.0, -1.0, 0],
    [1.0, 1.0, 90],
]
goals = [
    [1.0, -1.0],
]

[arena]
size = [4, 4]
walls = true
wall_height = 0.5

[rules]
max_steps = 100
collision_distance = 0.3
goal_radius = 0.3
collision_ends_episode = true
eval_episodes = 10

[[obstacle]]
kind = "box"
at = [0.0, 0.0]
size = [0.5, 0.5, 0.5]
yaw_deg = 0
'''
worlds = {
    # A 10 000 km room renders and plays; the planner's grid and the map would not fit in memory.
    'arena_ten_thousand_km': ('size', WORLD.replace('size = [4, 4]', 'size = [1e7, 1e7]'), 'map plan', 'map'),
    'arena_zero': ('size', WORLD.replace('size = [4, 4]', 'size = [0, 4]')),
    'arena_negative': ('size', WORLD.replace('size = [4, 4]', 'size = [-4, 4]')),
    'arena_nan': ('size', WORLD.replace('size = [4, 4]', 'size = [nan, 4]')),
    'arena_one_number': ('size', WORLD.replace('size = [4, 4]', 'size = [4]')),
    'wall_height_negative': ('wall_height', WORLD.replace('wall_height = 0.5', 'wall_height = -0.5')),
    'starts_empty': ('starts', WORLD.replace('starts = [\n    [-1.0, -1.0, 0],\n    [1.0, 1.0, 90],\n]', 'starts = []')),
    'start_in_obstacle': ('[0.1, 0.0, 0]', WORLD.replace('[1.0, 1.0, 90]', '[0.1, 0.0, 0]')),
    'start_outside_arena': ('[9.0, 1.0, 90]', WORLD.replace('[1.0, 1.0, 90]', '[9.0, 1.0, 90]')),
    'start_nan': ('[nan, 1.0, 90]', WORLD.replace('[1.0, 1.0, 90]', '[nan, 1.0, 90]')),
    'start_two_numbers': ('[1.0, 1.0]', WORLD.replace('[1.0, 1.0, 90]', '[1.0, 1.0]')),
    'goal_in_obstacle': ('[0.0, 0.1]', WORLD.replace('[1.0, -1.0],', '[0.0, 0.1],')),
    'goal_outside_arena': ('[1.0, -9.0]', WORLD.replace('[1.0, -1.0],', '[1.0, -9.0],')),
    'obstacle_kind_unknown': ('kind', WORLD.replace('kind = "box"', 'kind = "pyramid"')),
    'obstacle_size_zero': ('size = [0', WORLD.replace('size = [0.5, 0.5, 0.5]', 'size = [0, 0.5, 0.5]')),
    'obstacle_size_negative': ('size = [-', WORLD.replace('size = [0.5, 0.5, 0.5]', 'size = [-0.5, 0.5, 0.5]')),
    'obstacle_size_huge': ('size = [1e30', WORLD.replace('size = [0.5, 0.5, 0.5]', 'size = [1e30, 0.5, 0.5]')),
    'wall_endless': ('to', WORLD.replace('kind = "box"\nat = [0.0, 0.0]\nsize = [0.5, 0.5, 0.5]\nyaw_deg = 0', 'kind = "wall"\nfrom = [0.0, 0.0]\nto = [1e30, 0.0]')),
    'sphere_radius_inf': ('radius', WORLD.replace('kind = "box"\nat = [0.0, 0.0]\nsize = [0.5, 0.5, 0.5]\nyaw_deg = 0', 'kind = "sphere"\nat = [0.0, 0.0]\nradius = inf')),
    'obstacle_without_size': ('-', WORLD.replace('size = [0.5, 0.5, 0.5]\n', '')),
    'obstacle_unknown_key': ('colour', WORLD.replace('yaw_deg = 0', 'yaw_deg = 0\ncolour = "red"')),
    'max_steps_zero': ('max_steps', WORLD.replace('max_steps = 100', 'max_steps = 0')),
    'max_steps_negative': ('max_steps', WORLD.replace('max_steps = 100', 'max_steps = -5')),
    'collision_distance_negative': ('collision_distance', WORLD.replace('collision_distance = 0.3', 'collision_distance = -0.3')),
    'goal_radius_negative': ('goal_radius', WORLD.replace('goal_radius = 0.3', 'goal_radius = -1.0')),
    'jitter_too_wide': ('start_jitter_m', WORLD.replace('eval_episodes = 10', 'eval_episodes = 10\nstart_jitter_m = 1.0')),
    'jitter_yaw_too_wide': ('start_jitter_yaw_deg', WORLD.replace('eval_episodes = 10', 'eval_episodes = 10\nstart_jitter_yaw_deg = 360')),
    'eval_episodes_zero': ('eval_episodes', WORLD.replace('eval_episodes = 10', 'eval_episodes = 0')),
    'arena_unknown_key': ('floor_colour', WORLD.replace('walls = true', 'walls = true\nfloor_colour = 3')),
    'no_arena': ('-', WORLD.replace('[arena]\nsize = [4, 4]\nwalls = true\nwall_height = 0.5\n', '')),
    'not_toml': ('-', '[[[ not a world\n'),
    'empty_file': ('-', ''),
}
for name, (key, text, *more) in worlds.items():
    with open(os.path.join(here, 'worlds', name + '.toml'), 'w') as f:
        f.write(f'# key: {key}\n' + ''.join(f'# {h}: {v}\n' for h, v in zip(['commands', 'unlocated'], more)) + text)
print(len(out), 'configs,', len(worlds), 'worlds')
