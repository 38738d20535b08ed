"""The drive kernel's vectors, named: the layouts of its parameter, state
and output vectors and the bits of its flags word (see
:mod:`cnc_axis_drive.kernel` for what each means).

Kept apart from the compiled kernel so that whoever only reads the drive's
outputs (the analysis node, the bag reader, the report) loads without numba.
"""

# parameter vector layout (floats handed to the kernel)
P_TS, P_KP, P_KD, P_FFV, P_FFA, P_KC, P_UMAX, P_WORDMAX, P_BLU, P_QENC = range(10)
P_KG, P_FERR, P_FC, P_BACKLASH, P_DELAY, P_R, P_KA, P_KTH, P_KV, P_KT, P_HASL = range(10, 21)
N_P = 21

# state vector layout
S_I, S_W, S_TH, S_XL, S_EPREV, S_VPREV, S_UPREV, S_FAULT, S_K = range(9)
N_S = 9

# output vector layout of one sample
O_ENC, O_LOAD, O_VEL, O_CUR, O_DAC, O_WORD, O_FERR, O_FLAGS = range(8)
N_O = 8
OUTPUT_NAMES = ("enc_m", "load_m", "vel_m_s", "current_a", "dac_v", "dac_word", "ferr_m", "flags")

FLAG_SATURATED = 1
FLAG_FAULT = 2
FLAG_FAULT_TRIPPED = 4
