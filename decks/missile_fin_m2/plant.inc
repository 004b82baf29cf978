$ NL plant (paper figure 4) at Mach 2.0, piston theory, included by every case deck
$ Generic missile, soft fin 4 actuator (decks/missile_fin, make_decks.py; see docs/missile_fin.md)
INCLUDE '../missile_fin/modes.inc'
INCLUDE '../missile_fin/aero.inc'
$ remove the fictitious inertia of the modified modes (paper 2.3.1)
CMASS2,901,-0.2199,240,5
$ remove the reduced actuator spring still in the modes: the loop carries the actuator
CELAS2,902,-0.6,294,4
$ fictitious stabilizing spring KF = 2 k0 (cancelled by CANCEL until the switch)
CELAS2,903,120,294,4
SENSOR,TH,294,4,DISP
GAIN,CANCEL,TH,120
$ MT = +KF TH - M(TH): cancel the fictitious spring, apply the actuator's restoring moment
SUM,MT,CANCEL,1.0,MACT,-1.0
SWITCH,SW,MT,0.8
ACTUATOR,1,294,4,SW,1.0
$ 1-cosine hinge-moment impulse (Nm), half a flutter period (8.494 ms)
DFORCE,1,294,4,1.0,OMCOS,0.005,0.00849417
TIMEF,1,0.0,1.2,0.00016
AERO,0,136.4,1.225,0.1,2.0
$ first-order piston theory on every strip (docs/piston.md)
PISTON,1,NO,1.4,STRIPTH
OUTGRID,294,4
OUTGRID,1804,3
LOOP,HL,TH,MACT
