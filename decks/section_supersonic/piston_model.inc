$ piston_model.inc -- the linear model of the supersonic section (included by piston_linear.dat)
$ The structure is that of decks/section/section_model.inc (the modes the paper's way);
$ the aerodynamics are first-order piston theory on a STRIPTH strip at Mach 2 (see flutter_piston.dat).
$ ---- structure: the modes the paper's way (section 2.3.1) -------------------------------
$ modes of the section with a fictitious pitch inertia I_f = 50 I_alpha
$ added and NO pitch spring: mode 1 is the rigid (0 Hz) pitch about the hinge, mode 2 the plunge.
$ section: m = 19.2423 kg, S_alpha = 0.962113 kg m, I_alpha = 1.15454 kg m^2,
$ K_h = 12154.5 N/m, K_alpha = 4557.92 N m/rad (f_theta = 10 Hz, f_h = 4 Hz).
$     MID  FREQ (Hz)           GENM
MODE, 1, 0.0, 58.88130030991
MODE, 2, 4.001634988828, 19.22653420667
$ mode-shape rows: grid 1 comp 3 = plunge h (m, down), comp 5 = pitch (rad, nose-up)
$    G  C  mode 1      mode 2
PHI, 1, 3, 0.0, 1.0
PHI, 1, 5, 1.0, -0.01633986928105
$ remove the fictitious inertia again (exact in modal coordinates): GM += -I_f r^T r
CMASS2, 101, -57.72676500971, 1, 5
$ fictitious pitch spring KF = 2 K_alpha: keeps the linear core stable (up to about
$ 1.5 U_F); GAIN CANCEL below cancels it until the SWITCH, then it makes the response decay
CELAS2, 102, 9115.845344008, 1, 5
$ ---- aerodynamics: first-order piston theory at Mach 2 on one strip ---------------------
$ elastic axis at a = +0.2 (see flutter_piston.dat); REFC = 2 b = 1 m; U_F = 606.9 m/s at 6.77 Hz
$     ACSID  V (m/s)  RHO (kg/m^3)  REFC (m)  MACH
AERO, 0, 590.0, 0.04, 1.0, 2.0
$        SID  B    A    WIDTH  GH CH  GA CA
STRIPTH, 1, 0.5, 0.2, 1.0, 1, 3, 1, 5
PISTON, 1
