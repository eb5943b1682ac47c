"""Take-off of a training run: the first env step at which the mean length of its last 50
training episodes reaches 100 steps (the obstacle room's episodes last up to 400), from
episodes.csv. Usage: python3 takeoff.py RUN_DIR..."""
import csv, sys

for run in sys.argv[1:]:
    rows = list(csv.DictReader(open(f"{run}/episodes.csv")))
    lengths, hit = [], None
    for r in rows:
        lengths.append(int(r["length"]))
        if len(lengths) >= 50 and sum(lengths[-50:]) / 50 >= 100:
            hit = (int(r["env_steps"]), int(r["episode"]))
            break
    last = rows[-1]
    where = f"env step {hit[0]} (episode {hit[1]})" if hit else "never"
    print(f"{run}: {where}; run ends at env step {last['env_steps']}, episode {last['episode']}")
