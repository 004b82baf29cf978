# Flutter speed against the impulse amplitude at Mach 2 (piston strips), all cases.
# dynresp sweep decks/missile_fin_m2/study.yaml   (make_decks.py writes this file)
deck: fin_softening.dat
series:
  - name: "linear, Mach 2"
    deck: fin_linear.dat
  - name: "softening, Mach 2"
    deck: fin_softening.dat
  - name: "softening + hysteresis, Mach 2"
    deck: fin_hysteresis.dat
  - name: "hysteresis, 0.16 M0, Mach 2"
    deck: fin_preload016.dat
  - name: "hysteresis, 0.8 M0, Mach 2"
    deck: fin_preload080.dat
grid:
  DFORCE.1.SCALE: [0.05, 0.1, 0.2, 0.3, 0.4, 0.6, 0.8, 1.2, 1.6, 2.4, 3.2]
boundary:
  field: AERO.V
  low: 100.0
  high: 700.0
  tol: 10.0
  unstable: [divergent]
jobs: 2
output: study.h5
