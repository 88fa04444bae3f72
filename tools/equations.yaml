# tools/equations.py: the notes' numbered equations and what README's coverage table needs.
# floor: the coverage the code may not fall below (test/test_equations.py checks it).
# left_out: equations no function implements, and why (quote the numbers: '2.10', not 2.10).
# equations: number -> formula, read from the notes by `tools/equations.py --notes NOTES`.
floor:
  cited: 218
  tested: 213
left_out:
  '2.13': 'the Laplace transform of a signal, y(t) -> Y(s): the code never transforms signals; it works
    with transfer functions built from the state-space model, (2.15)-(2.19) in control/lti.py'
  '2.14': 'the derivative rule y''(t) -> sY(s): used on paper to derive (2.16) from (2.15); the code
    starts from (2.16)-(2.18) (control/lti.py StateSpace.transfer_function)'
  '8.11': 'notation only: names the entries r_ij of R that (8.12)-(8.13) read; rotations.matrix_to_axis_angle
    implements those'
equations:
  '1.1': DOF of robot = total possible – number of constraints
  '1.2': \mathbf{q} = q_0 + q_1 i + q_2 j + q_3 k
  '1.3': \mathbf{R} = \begin{bmatrix} r_{11} & r_{12} & r_{13} \\ r_{21} & r...
  '1.4': \mathbf{T} = \begin{bmatrix} r_{11} & r_{12} & r_{13} & x \\ r_{21}...
  '2.1': \frac{dx(t)}{dt} = f(x, t, u)
  '2.2': y(t) = g(x, t, u)
  '2.3': \frac{dx(t)}{dt} = Ax(t) + Bu(t)
  '2.4': y(t) = Cx(t) + Du(t)
  '2.5': \dot{x} = Ax + Bu
  '2.6': y = Cx + Du
  '2.7': x(t) = e^{At}x(0) + \int_0^t e^{A(t-\xi)}Bu(\xi)d\xi
  '2.8': e^{At} = I + At + \frac{1}{2!}A^2t^2 + \frac{1}{3!}A^3t^3 + \dots
  '2.9': \dot{x} = ax
  '2.10': x(t) = e^{at}x(0)
  '2.11': \Delta_A(\lambda) = \det(\lambda I - A)
  '2.12': \Delta_A(\lambda_i) = 0
  '2.13': y(t) \to Y(s)
  '2.14': y'(t) \to sY(s)
  '2.15': \frac{dx(t)}{dt} = Ax(t) + Bu(t) \qquad y(t) = Cx(t) + Du(t)
  '2.16': sX(s) = AX(s) + BU(s) Y(s) = CX(s) + DU(s)
  '2.17': (sI - A)X(s) = BU(s)
  '2.18': X(s) = (sI - A)^{-1}BU(s) Y(s) = (C(sI - A)^{-1}B + D)U(s)
  '2.19': Y(s) = \frac{N(s)}{D(s)}U(s) = \frac{\beta_0 s^n + \beta_1 s^{n-1} ...
  '2.20': \sum F = F(t) - c\dot{x} - kx = m\ddot{x}
  '2.21': m_b s^2 + cs + k = 0
  '2.22': x = \begin{bmatrix} x \\ \dot{x} \end{bmatrix}
  '2.23': \begin{bmatrix} \dot{x} \\ \ddot{x} \end{bmatrix} = \begin{bmatrix}...
  '2.24': y = \begin{bmatrix} 1 & 0 \end{bmatrix} \begin{bmatrix} x \\ \dot{x...
  '2.25': \frac{x(s)}{F(s)} = \frac{1}{ms^2 + cs + k}
  '2.26': y = P(Ce + d) = P[C(r - y) + d]
  '2.28': u = K_p(x_r - x_m) + K_I \int (x_r - x_m)dt + K_D \frac{d(x_r - x_m...
  '2.29': H_c(s) = K_p(1 + \frac{1}{\tau_1 s} + \tau_D s)
  '2.30': \dot{x} = Ax + Bu
  '2.31': J = \int_0^\infty (x^T Q x + u^T R u) dt
  '2.32': PA + A^{T}P - PBR^{-1}B^{T}P + Q = 0
  '3.1': \frac{x}{x_r} = \frac{KG}{1 + KG} = \infty \to 1 + KG = 0
  '3.2': KG = -1
  '3.3': I = K(q_c - q_m)
  '3.4': I = K(\tau_c - \tau_m)
  '3.5': \tau_c = \tau_{load}
  '3.6': \tau_c = \tau_{load} + K_q(q_r - q)
  '3.7': x = fk(q)
  '3.8': \dot{x} = K_p(x_r - x)
  '3.9': \dot{q} = J^{-1}\dot{x}
  '3.10': F = K(x_r - x)
  '3.11': \tau = J^T F
  '3.12': \tau_c = \tau + \tau_{dyn}
  '3.13': F = F_r + K_F(F_r - F_m)
  '3.14': \tau = J^T F
  '3.15': \tau_c = \tau + \tau_{dyn}
  '3.16': \dot{x} = K_F(F_r - F)m
  '3.17': \dot{q} = J^{-1}\dot{x}
  '4.1': $x_1 = l_1 \cos q_1$ $x_2 = l_2 \cos(q_1 + q_2)$
  '4.2': $y = y_1 + y_2$ $y_1 = l_1 \sin q_1$ $y_2 = l_2 \sin(q_1 + q_2)$
  '4.3': \begin{bmatrix} x \\ y \end{bmatrix} = \begin{bmatrix} l_1 \cos(q_1...
  '4.4': J = \begin{bmatrix} \frac{\partial x}{\partial q_1} & \frac{\partia...
  '4.5': J = \begin{bmatrix} -l_1 \sin(q_1) - l_2 \sin(q_1 + q_2) & -l_2 \si...
  '4.6': \dot{x} = J(q)\dot{q}
  '4.7': \dot{q} = J^{-1}(q)\dot{x}
  '4.8': \tau = J^T(q)F
  '4.9': F = J^{-T}(q)\tau
  '4.10': J^{+} = J^{T}(JJ^{T})^{-1}
  '4.11': J^{+} = (J^{T}J)^{-1}J^{T}
  '4.12': \dot{q} = J^{-1} K_p(x_r - x)
  '4.13': J^{+} = J^{T}(JJ^{T} + \lambda I)^{-1}
  '4.14': J^{+} = (J^{T}J + \lambda I)^{-1}J^{T}
  '4.15': \dot{q} = J^{+} K_{p}(x_{r} - x)
  '5.1': \dot{q} = J^{+}\dot{x} + (I - J^{+}J)\dot{q}_{N}
  '5.2': \vec{x} = \vec{b_n} + \vec{l_n} + \vec{p_n}
  '5.3': M = m(N - 1 - J) + \sum_{i=1}^{J} f_i
  '6.1': L(q,\dot{q}) = T(q,\dot{q}) - V(q)
  '6.2': L(q, \dot{q}) = \sum_{i=1}^{n} (T_i(q, \dot{q}) - V_i(q))
  '6.3': \tau = \frac{d}{dt} \frac{\partial L}{\partial \dot{q}} - \frac{\pa...
  '6.4': \tau_i = \frac{d}{dt} \frac{\partial L}{\partial \dot{q}} - \frac{\...
  '6.5': \tau = M(q)\ddot{q} + C(q,\dot{q}) + G(q)
  '6.6': \tau_c = \tau_{dyn} + J^T(q)F \quad \tau_{dyn} = M(q)\ddot{q} + C(q...
  '6.7': F = K(x_r - x) - D\dot{x}
  '6.8': \ddot{q} = M^{-1}(q)(\tau - C(q, \dot{q}) - G(q) - J^{T}(q)F_{ext})...
  '6.9': \dot{q} = \int \ddot{q}dt \quad q = \int \dot{q}dt
  '6.10': F = D\dot{x}
  '6.11': \dot{x} = \frac{1}{D}F
  '6.12': \bar{J} = M^{-1}J^{T}(JM^{-1}J^{T})^{-1}
  '6.13': \bar{J} = M^{-1}J^{T}(JM^{-1}J^{T})^{-1}
  '6.14': \tau = J^{T}(q)F + M(I - J^{+}J)(M(I - J^{+}J))^{+}\tau_{N}
  '7.1': _{i}^{i-1}T = Trans_{z_{i-1}}(d_i) \cdot Rot_{z_{i-1}}(\theta_i) \c...
  '7.2': Z \cdot X =_{i}^{i-1} T = \begin{bmatrix} \cos \theta_{i} & -\sin \...
  '7.3': '{}_{B}^{A}T = \begin{bmatrix} a_{1} & b_{1} & c_{1} & p_{x} \\ a_{2...'
  '7.4': '{}_{B}^{A}T^{-1} = \begin{bmatrix} a_{1} & a_{2} & a_{3} & -(p_{x}a...'
  '7.5': (T_1T_2)T_3 = T_1(T_2T_3)
  '7.6': T_1 T_2 \neq T_2 T_1
  '7.7': '{}_{3}^{0}T = {}_{1}^{0} T \cdot {}_{2}^{1} T \cdot {}_{3}^{2} T'
  '7.8': v_i = z_{i-1} \times (t_n - t_{i-1}) \cdot \dot{q}_i
  '7.9': \omega_i = z_{i-1} \cdot \dot{q}_i
  '7.10': v_i = z_{i-1} \cdot \dot{q}_i
  '7.11': \omega_i = 0
  '7.12': J_v = \begin{cases} z_{i-1} \times (t_n - t_{i-1}) \cdot \dot{q}_i ...
  '8.1': v = \omega \times r
  '8.2': q(\tau) = \alpha_3 \tau^3 + \alpha_2 \tau^2 + \alpha_1 \tau + \alpha_0
  '8.3': \dot{q}(\tau) = 3\alpha_3 \tau^2 + 2\alpha_2 \tau + \alpha_1
  '8.4': q(0) = 0 v(0) = 0
  '8.5': q(T) = \pi/4 \qquad \qquad v(T) = 0
  '8.6': q(0) = \alpha_0
  '8.7': q(T) = \alpha_3 T^3 + \alpha_2 T^2 + \alpha_1 T + \alpha_0
  '8.8': \dot{q}(0) = \alpha_1
  '8.9': \dot{q}(T) = 3\alpha_3 T^2 + 2\alpha_2 T + \alpha_1
  '8.10': \begin{bmatrix} 1 & 0 & 0 & 0 \\ 0 & 1 & 0 & 0 \\ 1 & T & T^2 & T^3...
  '8.11': R = \begin{bmatrix} r_{11} & r_{12} & r_{13} \\ r_{21} & r_{22} & r...
  '8.12': r = \frac{1}{2\sin\theta} \begin{bmatrix} r_{32} - r_{23} \\ r_{13}...
  '8.13': \theta = \cos^{-1}\left(\frac{r_{11} + r_{22} + r_{33} - 1}{2}\right)
  '8.14': e_O = r\sin\theta \text{ for } -\pi/2 < \theta < \pi/2
  '8.15': R(\theta, r) = R_{ref} R_{act}^T
  '8.16': R_{ref} = \begin{bmatrix} n_{ref} & s_{ref} & a_{ref} \end{bmatrix}
  '8.17': R_{act} = \begin{bmatrix} n_{act} & s_{act} & a_{act} \end{bmatrix}
  '8.18': e_O = \frac{1}{2}(n_{act} \times n_{ref} + s_{act} \times s_{ref} +...
  '8.19': n_{act}^T n_{ref} \ge 0
  '8.20': s_{act}^T s_{ref} \ge 0
  '8.21': a_{act}^T a_{ref} \ge 0
  '8.22': q = (q_0, q_1, q_2, q_3)
  '8.23': q_0 = \frac{1}{2}\sqrt{r_{11} + r_{22} + r_{33} + 1}
  '8.24': q_1 = \frac{1}{2} sgn(r_{32} - r_{23}) \sqrt{r_{11} - r_{22} - r_{3...
  '8.25': q_2 = \frac{1}{2} sgn(r_{13} - r_{31}) \sqrt{r_{22} - r_{33} - r_{1...
  '8.26': q_3 = \frac{1}{2} sgn(r_{21} - r_{12}) \sqrt{r_{33} - r_{11} - r_2 ...
  '8.27': q_2 = \frac{\sin(1-T)\theta}{\sin(\theta)} q_0 + \frac{\sin(T\theta...
  '9.1': \xi_I = \begin{bmatrix} x \\ y \\ \theta \end{bmatrix}
  '9.2': R(\theta) = \begin{bmatrix} \cos \theta & \sin \theta & 0 \\ -\sin ...
  '9.3': \dot{\xi}_R = R(\theta)\dot{\xi}_I = \begin{bmatrix} \cos\theta & \...
  '9.4': v = \dot{\phi}r = \dot{x}_R \sin(\alpha + \beta) - \dot{y}_R \cos(\...
  '9.5': \dot{\phi}r = \begin{bmatrix} \sin(\alpha + \beta) & -\cos(\alpha +...
  '9.6': \left[\sin(\alpha + \beta) - \cos(\alpha + \beta) - l\cos\beta\righ...
  '9.7': \dot{x}_R \cos(\alpha + \beta) + \dot{y}_R \sin(\alpha_\beta) + \do...
  '9.8': \left[\cos(\alpha + \beta) \quad \sin(\alpha + \beta) \quad l\sin\b...
  '9.9': J_1(\beta_s)R(\theta)\dot{\xi}_I + J_2\dot{\phi} = 0
  '9.10': \phi(t) = \begin{bmatrix} \phi_f(t) \\ \phi_s(t) \end{bmatrix}
  '9.11': J_1(\beta_s) = \begin{bmatrix} J_{1f} \\ J_{1s}(\beta_s) \end{bmatrix}
  '9.12': J_2 = \operatorname{diag}(r_1, \dots, r_N)
  '9.13': C(\beta_s)R(\theta)\dot{\xi}_I = 0
  '9.14': C_1(\beta_s) = \begin{bmatrix} C_{1f} \\ C_{1s}(\beta_s) \end{bmatrix}
  '9.15': \begin{bmatrix} 1 & 0 & -l \end{bmatrix} R(\theta)\dot{\xi}_I - r\d...
  '9.16': \begin{bmatrix} 1 & 0 & l \end{bmatrix} R(\theta) \dot{\xi}_I - r \...
  '9.17': \begin{bmatrix} 0 & 1 & 0 \\ 0 & 1 & 0 \end{bmatrix} R(\theta)\dot{...
  '9.18': \begin{bmatrix} J_1 \\ C_1 \end{bmatrix} R(\theta) \dot{\xi}_I = \b...
  '9.19': \dot{\xi}_I = R^T(\theta) \begin{bmatrix} 1 & 0 & -l \\ 1 & 0 & l \...
  '9.20': C(\beta_s) = \begin{bmatrix} C_f \\ C_s(\beta_s) \end{bmatrix} R(\t...
  '9.21': \delta_m = \dim N[C(\beta_s)] = 3 - \operatorname{rank}[C(\beta_s)]
  '9.22': \delta_s = \operatorname{rank}[C_s(\beta_s)]
  '9.23': \delta_M = \delta_m + \delta_s
  '9.24': \beta = \arctan\left(\frac{v}{u}\right) \approx \left(\frac{v}{u}\r...
  '9.25': \arctan\left(\frac{L}{R}\right) \approx \frac{L}{R}
  '9.26': \delta_o \approx \frac{L}{R + 0.5B} < \delta_i \approx \frac{L}{R -...
  '9.27': \cot \delta_o - \cot \delta_i = \frac{B}{L}
  '9.28': \frac{\sin(\delta - \beta)}{l_f} = \frac{\sin(0.5\pi - \delta)}{R}
  '9.29': \frac{\sin \beta}{l_r} = \frac{\sin(0.5\pi)}{R}
  '9.30': \frac{\sin \beta}{l_r} = \frac{1}{R}
  '9.31': \frac{\sin \beta}{l_r} = \frac{1}{R}
  '9.32': \tan \delta \cos \beta = \frac{l_f + l_r}{R}
  '9.33': \dot{\psi} = \frac{V \cos \beta}{l_f + l_r} \tan \beta
  '9.34': \tan \beta = \frac{l_r}{l_f + l_r} \tan \delta
  '9.35': \dot{X} = V\cos(\psi + \beta)
  '9.36': \dot{Y} = V\sin(\psi + \beta)
  '9.37': \dot{\psi} = \frac{V \cos \beta}{l_f + l_r} \tan \delta
  '9.38': \beta = \arctan\left(\frac{l_r}{l_f + l_r} \tan \delta\right)
  '9.39': \alpha = \arctan\left(\frac{V_{yw}}{V_{xw}}\right)
  '9.40': F_{yf} = C_{\alpha f} \alpha_f
  '9.41': F_{vr} = C_{\alpha r} \alpha_r
  '9.42': \frac{\pi}{2} + \alpha_f - \delta + \frac{\pi}{2} - \alpha_r + \fra...
  '9.43': \delta = \frac{L}{R} + \alpha_f - \alpha_r
  '9.44': \delta = \frac{L}{R} + \frac{F_{yf}}{C_{\alpha f}} - \frac{F_{yr}}{...
  '9.45': a_y = \frac{u^2}{R}
  '9.46': r = \frac{u}{R}
  '9.47': \rho = \frac{1}{R}
  '9.48': \sum F_y = F_{yf} + F_{yr} = ma_y = \frac{mu^2}{R}
  '9.49': \sum M_z = l_f F_{yf} - l_r F_{yr} = 0
  '9.50': \to F_{yf} = \frac{l_r}{l_f} F_{yr}
  '9.51': F_{yr} = \frac{l_f}{L} \frac{mu^2}{R}
  '9.52': F_{yf} = \frac{l_r}{L} \frac{mu^2}{R}
  '9.53': \delta = \frac{L}{R} + K_{us} \frac{a_y}{a}
  '9.54': K_{us} = \frac{mg}{L} \left( \frac{l_r}{C_{\alpha f}} - \frac{l_f}{...
  '9.55': r = \frac{u}{R}
  '9.56': a_y = \frac{u^2}{R}
  '9.57': \delta = \frac{r}{u} \left( L + K_{us} \frac{u^2}{g} \right)
  '9.58': G_{yaw}^{ss} = \frac{r}{\delta}|_{ss} = \frac{u}{L + \frac{K_{us}u^...
  '9.59': V_{char} = \sqrt{\frac{gL}{K_{us}}}
  '9.60': V_{crit} = \sqrt{\frac{gL}{-K_{us}}}
  '9.61': \dot{R} = u\hat{i} + v\hat{j}
  '9.62': \ddot{R} = \dot{u}\hat{i} + u\dot{\hat{i}} + \dot{v}\hat{j} + v\dot...
  '9.63': \Delta \hat{i} = r \Delta t \hat{j}
  '9.64': \Delta \hat{j} = -r\Delta t \hat{i}
  '9.65': \dot{\hat{i}} = r\hat{j}
  '9.66': \dot{\hat{j}} = -r\hat{i}
  '9.67': \ddot{R} = (\dot{u} - vr)\hat{i} + (\dot{v} + ur)\hat{j}
  '9.68': ma_x = 0
  '9.69': ma_y = m(\dot{v} + ur) = \sum F_y
  '9.70': I_z \dot{r} = \sum M_z
  '9.71': \sum F_y \approx F_{yf} + F_{yr}
  '9.73': u = \text{constant}
  '9.74': m(\dot{v} + ur) = F_{yf} + F_{yr}
  '9.75': I_z \dot{r} = l_f F_{uf} - l_r F_{ur}
  '9.76': F_{yf} = C_{\alpha f} \alpha_f
  '9.77': F_{yr} = C_{\alpha r} \alpha_r
  '9.78': \alpha_f = \delta - \frac{v + l_f r}{u} = -\beta + \delta - \frac{l...
  '9.79': \alpha_r = -\frac{v - l_r r}{u} = -\beta + \frac{l_r r}{u}
  '9.80': \dot{v} = -\left(\frac{C_{\alpha f} + C_{\alpha r}}{mu}\right)v + \...
  '9.81': \dot{r} = \left(\frac{l_r C_{\alpha r} - l_f C_{\alpha f}}{I_z u}\r...
  '10.1': \dot{x} = Ax + Bu
  '10.2': y = Cx + Du
  '10.3': y_e = y_{des} - y
  '10.4': \psi_e = \psi_{des} - \psi
  '10.5': \delta = \psi_e + \arctan \frac{ky_e}{y_e}
  '10.6': \ddot{y}_e = \ddot{y}_{des} - a_y
  '10.7': \ddot{y}_e = \frac{u^2}{R} - (\ddot{y} + u\dot{\psi})
  '10.8': \ddot{y}_e = u\dot{\psi}_{des}.\ddot{y} - u\dot{\psi} = u(\dot{\psi...
  '10.9': \dot{y}_e = -\dot{y} + u(\psi_{des} - \psi), \text{ if } u \text{ i...
  '10.10': \dot{\psi}_e = \dot{\psi}_{des} - \dot{\psi} = \frac{u}{R} - \dot{\...
  '10.11': \delta = \delta_{fb} + \delta_{ff}
  '10.12': \delta = \begin{bmatrix} k_{y_e} & k_{\dot{y}_e} & k_{\dot{\psi}_e}...
  '10.13': \delta_{ff} = \delta_{ssc} - k_{\psi_e} \beta_{ssc}
  '10.14': \delta_{ff} = \delta_{ssc} = \left(\frac{L}{u} + K_{us}u\right)\dot...
  '10.15': \delta = k_{y_e} y_e + k_{\psi_e} \psi_e + \delta_{ff}
  '10.16': k_{y_e}(y_e + x_{la}\psi_e) + \delta_{ff}
  '10.17': \delta = k_{y_m} y_m
  '10.18': \delta = k_{y_m} y_m = k_{y_m} (y_e + x_{la} \psi_e + y_{road})
