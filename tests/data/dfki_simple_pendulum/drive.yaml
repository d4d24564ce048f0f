# The publishers' identification (system_identification.txt) without its Coulomb term and
# offset: m_g = m cx g = 0.1022 kg m * 9.81 m/s^2.
model: drive
params: {J: 0.06259, k_u: 1.0, F_v: 0.04707, m_g: 1.002582}
