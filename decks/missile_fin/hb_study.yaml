# The paper figure 17 study with the describing-function curve of each series (hb: true).
# dynresp sweep decks/missile_fin/hb_study.yaml   (docs/describing.md; make_hb_figures.py)
deck: fin_linear.dat
series:
  - name: "linear"
    deck: fin_linear.dat
  - name: "softening"
    deck: fin_softening.dat
  - name: "softening + hysteresis"
    deck: fin_hysteresis.dat
  - name: "hysteresis, 0.16 M0"
    deck: fin_preload016.dat
  - name: "hysteresis, 0.8 M0"
    deck: fin_preload080.dat
grid:
  DFORCE.1.SCALE: [0.05, 0.1, 0.2, 0.3, 0.4, 0.6, 0.8, 1.2, 1.6, 2.4, 3.2]
boundary:
  field: AERO.V
  low: 80.0
  high: 160.0
  tol: 0.5
  unstable: [divergent]
jobs: 2
hb: true
output: hb_study.h5
