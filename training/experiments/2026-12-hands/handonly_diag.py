#!/usr/bin/python3
"""Diagnostic (session 4): accuracy of a sum-fusion hand classifier's two heads apart (hand-only,
person-only) and together on val, per distance bin, at the located and at the labelled hand centres.
Usage: handonly_diag.py LOCATOR.pt CLASSIFIER.pt DATA CACHE (person-only is meaningful for sum fusion only)."""
import sys

import numpy as np
import torch
sys.path.insert(0, "/work/main/training")
torch.set_num_threads(1)
from urgr_train.hand_stage import load_hand_checkpoint, classifier_dataset
from urgr_train.hand_dataset import HandClassifierDataset, hand_centre
from urgr_train.engine import validation_loader
LOC, CLS, DATA, CACHE = sys.argv[1:5]
loc,_=load_hand_checkpoint(LOC,'hand_locator')
cls,_=load_hand_checkpoint(CLS,'hand_classifier')
ds,located=classifier_dataset(DATA,'val',loc,64,0.45,a=6.5,cache_dir=CACHE)
def run(dataset):
    out=[]
    with torch.no_grad():
        for b in validation_loader(dataset,64,0):
            logits,hand=cls(b['hand'],b['features'],with_aux=True)
            out.append(torch.stack([logits.argmax(1),hand.argmax(1),(logits-hand).argmax(1),b['label']],1))
    return torch.cat(out).numpy()
recs=ds.records
lab=np.array([hand_centre(r) if hand_centre(r) else located[0][i].tolist() for i,r in enumerate(recs)])
ds_lab=HandClassifierDataset(DATA,'val',64,0.45,(lab,located[1]),a=6.5,records=recs,cache_dir=CACHE)
bins=[2,5,10,15,20,25,28.1]
for name,d in (('located',ds),('labelled',ds_lab)):
    r=run(d)
    print(name,'all: full %.3f hand-only %.3f person-only %.3f'%tuple((r[:,k]==r[:,3]).mean() for k in range(3)))
    dist=np.array([x['distance_m'] for x in recs])
    for i in range(6):
        m=(dist>=bins[i])&(dist<bins[i+1])
        print('  %s-%s m n=%d full %.3f hand %.3f person %.3f'%(bins[i],bins[i+1],m.sum(),*((r[m,k]==r[m,3]).mean() for k in range(3))))
