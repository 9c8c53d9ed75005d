#!/bin/sh
# Regenerates the figures and tables of docs/analysis.md ("The studies on 806768 and on our own
# champion"): the paper's tree 806768 and the champion of a paper-default run of our own.
#   sh docs/figures/make.sh RUN      (RUN: a run directory, e.g. from `btc evolve --ea paper --seed 5`)
# About 10 minutes on 2 cores. Tables go to docs/figures/*.txt, figures to docs/figures/*.png.
set -e
RUN=${1:?usage: sh docs/figures/make.sh RUN}
BTC=${BTC:-.venv/bin/btc}
F=docs/figures
cp "$RUN/best.bt" $F/champion.bt
$BTC sim examples/806768.bt --seed 806768 --log $F/806768.npz > /dev/null
$BTC render $F/806768.npz -o $F/trails_806768.png > /dev/null
$BTC metrics $F/806768.npz "$RUN" > $F/metrics.txt
$BTC som "$RUN" --min-fitness 0.1 --grid 2x3 -o $F/som.png --json $F/som.json > $F/som.txt
$BTC runs group "$RUN" > $F/group.txt
$BTC perturb examples/806768.bt $F/champion.bt examples/forward.bt -o $F/perturb.png --json $F/perturb.json > $F/perturb.txt
$BTC scale examples/806768.bt -o $F/scale_806768.png --json $F/scale_806768.json > $F/scale_806768.txt
$BTC scale $F/champion.bt -o $F/scale_champion.png --json $F/scale_champion.json > $F/scale_champion.txt
$BTC tune examples/806768.bt -o examples/806768_cma.bt --figure $F/tune_806768.png --json $F/tune_806768.json > $F/tune_806768.txt
$BTC tune $F/champion.bt -o $F/champion_cma.bt --figure $F/tune_champion.png --json $F/tune_champion.json > $F/tune_champion.txt
rm -f $F/806768.npz
