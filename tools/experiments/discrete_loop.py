"""Numpy model of the SIL's discretisation of paper cases 1 and 2 (10-ring).

    .venv/bin/python tools/experiments/discrete_loop.py ALG [DELAY]

ALG 1 or 2; DELAY 1 makes Algorithm 1 pair its own w_i(k) with the
neighbours' w_j(k-1) (a one-step-delayed exchange) instead of w_j(k).
Same discretisation as the firmware and plant (forward Euler of the filter,
exact zero-order hold of the double integrators and of the inputs).  Used to
decide the step protocol (README, "Step protocol"); the SIL itself does not
use this file.
"""
import numpy as np, sys
n=10; p=2; dt=1e-3; T=20.0
A=np.zeros((n,n))
for i in range(n): A[i,(i+1)%n]=A[(i+1)%n,i]=1
L=np.diag(A.sum(1))-A
b=np.arange(-4,6,dtype=float)
x=np.stack([0.1*b,-0.2*b],1); v=np.stack([0.2*b,0.1*b],1)
idx=np.arange(1,n+1)[:,None]
_args=sys.argv[1:]
if _args[:1] in (["-h"],["--help"]):
    print(__doc__.strip()); sys.exit(0)
if not 1<=len(_args)<=2 or _args[0] not in ("1","2") or (len(_args)>1 and _args[1] not in ("0","1")):
    # (a bad ALG or DELAY was a ValueError traceback, and --help one too)
    sys.exit("usage: discrete_loop.py ALG [DELAY]   (ALG 1 or 2, DELAY 0 or 1; --help for more)")
alg=int(_args[0]); delay=int(_args[1]) if len(_args)>1 else 0
if alg==1:
    al,ga,be=20.,5.,400.; r=x.copy(); vr=v.copy()
    def ar(t): return 0.1*np.stack([np.sin(5*t)+np.mod(t,2), np.cos(5*t)+np.mod(t,2)],0)[None,:]*idx
else:
    ka,al,ga,be=2.,10.,50.,450.; r=np.zeros((n,p)); vr=np.tile(-0.1*idx,(1,2))
    def ar(t): return 0.1*np.array([np.sin(t),np.cos(t)])[None,:]*idx
ups=np.zeros((n,p)); wprev=None
steps=int(round(T/dt)); errs=[]
for k in range(steps+1):
    t=k*dt; a=ar(t)
    y=L@x
    w=ups-al*y
    ep=np.abs(x-r.mean(0)).max(); ev=np.abs(v-vr.mean(0)).max(); errs.append((t,ep,ev,np.abs(x.sum(0)-r.sum(0)).max()))
    if k==steps: break
    if alg==1:
        wn = w if (delay==0 or wprev is None) else wprev
        # agent i uses own current w_i, neighbours' w_j (possibly previous)
        dW=np.zeros((n,p)); sW=np.zeros((n,p))
        for i in range(n):
            for j in np.nonzero(A[i])[0]:
                d=w[i]-wn[j]; dW[i]+=d; sW[i]+=np.sign(d)
        u=-al*y+be*dW+ga*sW+a
        dups=y-be*dW-ga*sW-a
        wprev=w.copy()
    else:
        u=-ka*(x-r)-ka*(v-vr)-al*y+be*w+ga*np.sign(w)+a
        dups=y-be*w-ga*np.sign(w)-ka*r-ka*vr-a
    ups=ups+dt*dups
    x=x+dt*v+0.5*dt*dt*u; v=v+dt*u
    r=r+dt*vr+0.5*dt*dt*a; vr=vr+dt*a
    if not np.all(np.isfinite(x)): print("diverged at",t); break
e=np.array(errs); last=e[:,0]>=T-5
print("alg",alg,"delay",delay,"max_pos_err last5s %.3g max_vel_err %.3g sumdrift %.3g"%(e[last,1].max(),e[last,2].max(),e[:,3].max()))
for tt in [1,2,5,10,15,20]:
    i=int(tt/dt); 
    if i<len(e): print(tt, e[i])
print("x final",x[:2], "avg r", r.mean(0))
