"""A marc-sil/1 client in a few lines of Python (docs/sil.md): PD on the encoder plus the
nominal unbalance torque fed forward, the sketch of README's "Your own controller" over
the pipe. Only the standard library; run by marc as ["python3", "client.py"]."""
import json
import math
import os
import struct
import sys

hello = json.loads(sys.stdin.buffer.readline())          # marc's hello: one line of JSON
n, w = hello["nominal"], 10 * math.pi
kp, kd, T = 3 * n["J"] * w**2, 3 * n["J"] * w - n["D"], hello["Ty"]
os.write(1, b'{"protocol": "marc-sil/1", "name": "python PD + U sin"}\n')
e_prev = None
while len(msg := sys.stdin.buffer.read(48)) == 48:      # end of file: marc says bye
    k, t, y, theta_d, omega_d, alpha_d = struct.unpack("<Q5d", msg)
    e = theta_d - y
    de = 0.0 if e_prev is None else (e - e_prev) / T
    e_prev = e
    os.write(1, struct.pack("<d", n["U"] * math.sin(theta_d) + kp * e + kd * de))
