# Regression suite of the typical-section decks: `dynresp check decks/section` reruns each deck
# and compares it with the reference stored beside it (NAME.ref.h5; rewrite with --update after
# an intended change of the numerics, and say why in the commit).
defaults: {rtol: 1.0e-7, atol: 1.0e-14}
signals:
  TH: {}
  MEL: {}
  SW: {}
  outputs/1_3: {}
status: true
decks: [section_linear.dat, section_softening.dat, section_hysteresis.dat, section_preload.dat,
        section_hardening.dat, section_freeplay.dat, main_demo.dat]
