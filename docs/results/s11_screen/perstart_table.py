# obstacles_eval per start (collision %) for each run directory given: the two starts beside each obstacle
import json,sys
names=['crate','crate','column','column','ball','ball','table','table','corner','corner','bay','bay']
print('| run | all | '+' | '.join(f'{n} {i%2+1}' for i,n in enumerate(names))+' |')
print('|---|---|'+'---|'*12)
for r in sys.argv[1:]:
    d=json.load(open(r+'/eval-obstacles_eval/eval.json'))
    print(f"| {r.rstrip('/').split('/')[-1]} | {d['collision_pct']:.1f} | "+' | '.join(f"{s['collision_pct']:.0f}" for s in d['per_start'])+' |')
