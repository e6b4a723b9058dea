"""Diagnosis of the pump-cover translation bias (issue 4; docs/registration.md).

A numpy re-implementation of the point-to-plane fine step, run from the TRUE
pose of two simulated views (tests/data/multisensor/pump_cover), to see where
different representations of the model surface put the fixed point. It reads
the ground truth, and `clean` also removes the recorded range noise: a
diagnosis, not a registration method. Needs numpy and scipy.

    python3 benches/registration_bias_modes.py A B MODE [clean]

A, B: view indices 0..2 (scene, model). MODE: plane (k-NN tangent plane, as
built), cent (plane through the neighbourhood centroid), imls (implicit MLS
over the KI nearest model points, Gaussian width H), compat (candidate among
KC nearest with the most compatible normal), robust (normal of the most
supported neighbourhood), two (both normals), sym (sum of normals); a mode
with `dens` in its name (e.g. plane-dens) also weights each pair by the
scene point's sampling area, the DP-th power of its distance to its 8th
nearest scene point (`mdens`: the paired model point's), so the sum
approximates a surface integral in which sparse grazing walls weigh more;
gicp is generalised ICP (Segal, Haehnel and Thrun 2009): each point a sample
of its k-NN tangent plane, covariance I - (1 - EPS) n n^T, each pair's full
offset weighed by the inverse of its two covariances' sum; a mode with
`agree` in its name (e.g. plane-agree) keeps only the pairs whose scene and
model normals agree within AG degrees (10); `tonly` (e.g. plane-tonly) holds
the rotation at the true one and solves for the translation alone; a mode
with huber, cauchy or tukey in its name (e.g. plane-cauchy) weighs each pair
by that M-estimator on its residual (iteratively reweighted, scale C times
the estimator's usual constant times the residuals' MAD as a sigma); a
mode with `mutual` in its name (e.g. plane-mutual) keeps only reciprocal
pairs (the model point's nearest scene point is the one paired with it);
with `wpca` (e.g. plane-wpca) the normals come from a Gaussian-weighted
covariance of the K neighbours, width WH times the median distance to the
8th.
Environment: K (normal neighbours, 16), KC, RHO, H, KI, TAU, DP (2), AG, EPS
(0.01), C (1), WH (1), IT (iterations, 60), OFFSET (start offset from the true pose in the
part frame, mm, e.g. OFFSET=0,0.05,0: a method whose fixed points are not
unique shows it as a result that depends on where it starts).
Prints the rotation (deg) and translation (mm, t0) of the fixed point, and
the translation at the scene centroid (tc).
"""
import numpy as np, sys, os
from pump_cover_views import compose_small_motion, ground_truth, rotation_angle_deg, view_in_part_frame
G=ground_truth()
def view(k):
    Q,f,_,sensor,r=view_in_part_frame(G,k,with_noise=True)
    return Q,f,r,np.array(sensor['laser_direction_part_frame'])
from scipy.spatial import cKDTree
a,b=int(sys.argv[1]),int(sys.argv[2]); mode=sys.argv[3]
clean='clean' in sys.argv; k=int(os.environ.get('K','16')); KC=int(os.environ.get('KC','6')); RHO=float(os.environ.get('RHO','1.0'))
S,fs,rs,ds=view(a); M,fm,rm,dm=view(b)
if clean: S=S-rs[:,None]*ds; M=M-rm[:,None]*dm
def shape(Pts):
    T=cKDTree(Pts); dd,nn=T.query(Pts,k+1); nb=Pts[nn[:,1:]]; X=nb-nb.mean(1)[:,None,:]
    if 'wpca' in mode:
        # Gaussian-weighted covariance about the point's own weighted
        # centroid, width WH x the median 8th-neighbour distance.
        h=float(os.environ.get('WH','1'))*np.median(dd[:,min(8,k)]); wt=np.exp(-(dd[:,1:]/h)**2)
        cw=(wt[:,:,None]*nb).sum(1)/wt.sum(1)[:,None]; X=(nb-cw[:,None,:])*np.sqrt(wt)[:,:,None]
    w,V=np.linalg.eigh(np.einsum('nki,nkj->nij',X,X)); N=V[:,:,0]; var=w[:,0]/w.sum(1)
    t1=np.cross(N,[0.3,0.5,0.8]); t1/=np.linalg.norm(t1,axis=1)[:,None]; t2=np.cross(N,t1)
    L=nb-Pts[:,None,:]; x=np.einsum('nki,ni->nk',L,t1); y=np.einsum('nki,ni->nk',L,t2)
    ang=np.sort(np.arctan2(y,x),1); gap=np.maximum(np.diff(ang,axis=1).max(1),ang[:,0]+2*np.pi-ang[:,-1]); border=gap>np.pi*0.75
    if 'robust' in mode:
        cand=nn  # own + neighbours' normals
        CN=N[cand]  # n,k+1,3
        L2=Pts[nn]-Pts[:,None,:]  # neighbours offsets incl self
        tau=float(os.environ.get('TAU','0.02'))
        # inliers of each candidate plane through point i
        inl=(np.abs(np.einsum('nci,nki->nck',CN,L2))<tau).sum(2)  # n,c
        score=inl - var[cand]  # tie-break by variance
        best=np.argmax(score,1); N=CN[np.arange(len(Pts)),best]
    C=nb.mean(1)
    return T,N,border,C
T,N,border,CM=shape(M)
DP=float(os.environ.get('DP','2'))
def area_weights(Pts):
    d8,_=cKDTree(Pts).query(Pts,9); w=d8[:,8]**DP; return w/w.mean()
WS=area_weights(S) if 'dens' in mode and 'mdens' not in mode else np.ones(len(S))
WM=area_weights(M) if 'mdens' in mode else np.ones(len(M))
if 'agree' in mode or 'compat' in mode or 'sym' in mode or 'two' in mode or 'gicp' in mode: _,Ns,_,_=shape(S)
EPS=float(os.environ.get('EPS','0.01'))
def plane_covariances(normals):
    return np.eye(3)[None]-(1-EPS)*np.einsum('ni,nj->nij',normals,normals)
if 'gicp' in mode: CS,CMv=plane_covariances(Ns),plane_covariances(N)
R=np.eye(3); t=np.array([float(x) for x in os.environ.get('OFFSET','0,0,0').split(',')]); cS=S.mean(0)
for it in range(int(os.environ.get('IT','60'))):
    P=S@R.T+t
    if 'compat' in mode:
        dist,jj=T.query(P,KC); ns=Ns@R.T
        c=np.abs(np.einsum('nki,ni->nk',N[jj],ns)); sc=dist**2+(RHO**2)*(1-c*c)
        pick=np.argmin(sc,1); j=jj[np.arange(len(P)),pick]; dist=dist[np.arange(len(P)),pick]
    else:
        dist,j=T.query(P)
    keep=~border[j]
    if 'mutual' in mode:
        # Reciprocal pairs only: the model point's nearest scene point is
        # the one paired with it.
        _,back=cKDTree(P).query(M[j]); keep&=back==np.arange(len(P))
    if 'agree' in mode:
        # Only pairs whose two k-NN normals agree within AG degrees.
        keep&=np.abs(np.einsum('ni,ni->n',Ns@R.T,N[j]))>np.cos(np.radians(float(os.environ.get('AG','10'))))
    reach=max(3*np.sqrt(np.mean(dist[keep]**2)),0.6); keep&=dist<reach
    n=N[j]
    if 'sym' in mode:
        ns=Ns@R.T; ns=ns*np.sign(np.einsum('ni,ni->n',ns,n))[:,None]; n=n+ns; n/=np.linalg.norm(n,axis=1)[:,None]
    r=np.einsum('ni,ni->n',P-(CM[j] if 'cent' in mode else M[j]),n)
    if 'imls' in mode:
        H=float(os.environ.get('H','0.3')); d2,jk=T.query(P,int(os.environ.get('KI','8')))
        nk=N[jk]; sg=np.sign(np.einsum('nki,ni->nk',nk,N[jk[:,0]])); nk=nk*sg[:,:,None]
        wk=np.exp(-(d2/H)**2); rk=np.einsum('nki,nki->nk',P[:,None,:]-M[jk],nk)
        r=(wk*rk).sum(1)/np.maximum(wk.sum(1),1e-300); n=nk[:,0]
    J=np.hstack([np.cross(P-cS,n),n])[keep]; rr=r[keep]
    if 'two' in mode:
        n2=(Ns@R.T); r2=np.einsum('ni,ni->n',P-M[j],n2)
        J=np.vstack([J,np.hstack([np.cross(P-cS,n2),n2])[keep]]); rr=np.concatenate([rr,r2[keep]])
    if 'two' not in mode:
        w=(WS*WM[j])[keep]
        for est,c0 in (('huber',1.345),('cauchy',2.385),('tukey',4.685)):
            if est in mode:
                # IRLS weights of an M-estimator on the residuals, scaled
                # by their MAD (sigma-consistent), C x the usual constant.
                u=np.abs(rr)/(float(os.environ.get('C','1'))*c0*1.4826*np.median(np.abs(rr)))
                w=w*(np.minimum(1,1/np.maximum(u,1e-300)) if est=='huber' else 1/(1+u*u) if est=='cauchy' else np.where(u<1,(1-u*u)**2,0))
        sw=np.sqrt(w); J=J*sw[:,None]; rr=rr*sw
    if 'gicp' in mode:
        # The pair's offset e and the motion's Jacobian Jp (3 x 6) at each
        # moved scene point, weighed by W = (C_model + R C_scene R^T)^-1.
        e=(P-M[j])[keep]; W=np.linalg.inv(CMv[j][keep]+np.einsum('ij,njk,lk->nil',R,CS[keep],R))
        q=(P-cS)[keep]; Jp=np.zeros((len(q),3,6)); Jp[:,:,3:]=np.eye(3)
        Jp[:,0,1]=q[:,2]; Jp[:,0,2]=-q[:,1]; Jp[:,1,0]=-q[:,2]; Jp[:,1,2]=q[:,0]; Jp[:,2,0]=q[:,1]; Jp[:,2,1]=-q[:,0]
        A=np.einsum('nai,nab,nbj->ij',Jp,W,Jp); J=np.hstack([np.cross(P-cS,N[j]),N[j]])[keep]
        x6=np.linalg.solve(A,-np.einsum('nai,nab,nb->i',Jp,W,e))
    else:
        if 'tonly' in mode:
            # The rotation held at the true one: a translation-only step.
            Jt=J[:,3:]; x6=np.concatenate([np.zeros(3),np.linalg.solve(Jt.T@Jt,-Jt.T@rr)])
        else:
            x6=np.linalg.solve(J.T@J,-J.T@rr)
    R,t=compose_small_motion(x6,cS,R,t)
    if np.linalg.norm(x6)<1e-10: break
ev=np.linalg.eigvalsh(J.T@J)
ang_=rotation_angle_deg(R)
print(f'{a}->{b} {mode} k={k} KC={KC} clean={clean} it={it} rot={ang_:.4f} t0={np.linalg.norm(t):.4f} tc={np.linalg.norm(R@cS+t-cS):.4f} pairs={keep.sum()}')
