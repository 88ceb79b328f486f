#!/usr/bin/env bash
# The same episodes in process and over gRPC (`rarbot robot serve` per object, loopback), on the
# models and objects of a `make demo-quick` run (or DIR): success side by side and whether the
# records are identical. usage: scripts/bridge_vs_in_process.sh [DIR] (default out/demo-quick)
set -euo pipefail
cd "$(dirname "$0")/.."
D=${1:-out/demo-quick}; OUTD=out/bridge-compare; mkdir -p $OUTD
objs=$(python3 -c "
import json; r=json.load(open('$D/results.json')); print(' '.join(sorted({e['object'] for e in r['episodes']})))")
BIN=build/cpp/cpp/apps/rarbot-deploy
COMMON="--buffer $D/buffer --align-model $D/models/align --encoder-model $(ls -d $D/models/enc_* | head -1) --episodes 5 --seed 7 --threads 1"
start=$(date +%s)
for o in $objs; do
  $BIN $COMMON --robot sim --objects $o --records $OUTD/$o.sim.jsonl --out $OUTD/$o.sim.json > /dev/null
done
t_sim=$(( $(date +%s) - start )); start=$(date +%s)
for o in $objs; do
  .venv/bin/python -m rarbot.cli robot serve --driver sim --object $o --address 127.0.0.1:50777 > $OUTD/serve.log 2>&1 &
  pid=$!
  for i in $(seq 100); do grep -q listening $OUTD/serve.log && break; sleep 0.2; done
  $BIN $COMMON --robot grpc://127.0.0.1:50777 --records $OUTD/$o.grpc.jsonl --out $OUTD/$o.grpc.json > /dev/null
  kill -TERM $pid; wait $pid || true
done
t_grpc=$(( $(date +%s) - start ))
echo "wall: in process $t_sim s, over gRPC $t_grpc s"
python3 - <<PY
import json,glob
tot={'sim':[0,0],'grpc':[0,0]}; same=0; n=0
for f in sorted(glob.glob('$OUTD/*.sim.json')):
    o=f.split('/')[-1][:-9]
    a=json.load(open(f)); b=json.load(open(f.replace('.sim.','.grpc.')))
    for k,r in (('sim',a),('grpc',b)):
        tot[k][0]+=sum(e['success'] for e in r['episodes']); tot[k][1]+=len(r['episodes'])
    ra=[json.loads(l) for l in open(f.replace('.json','.jsonl'))]; rb=[json.loads(l) for l in open(f.replace('.sim.json','.grpc.jsonl'))]
    for x,y in zip(ra,rb):
        n+=1
        strip=lambda r:[[i['predicted'],i['commanded']] for i in r['iterations']]+[r['outcome'],r['extra'],r['align_robot_s'],r['replay_robot_s']]
        same+=strip(x)==strip(y)
    print(o, [e['success'] for e in a['episodes']], [e['success'] for e in b['episodes']])
print('success in process', tot['sim'], 'over gRPC', tot['grpc'], 'identical records', same, 'of', n)
PY
