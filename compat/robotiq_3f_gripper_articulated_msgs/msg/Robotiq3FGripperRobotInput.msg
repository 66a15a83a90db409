# The 3-finger gripper's input registers (its status), one byte each: activation, mode,
# go-to, activation/mode-change status (gIMC: 0 reset, 1 activating, 2 changing mode,
# 3 done), motion status (gSTA: 0 moving, 1 or 2 stopped early, 3 reached), each finger's
# and the scissor's object detection (0 moving, 1 or 2 contact, 3 at the request), the
# fault status (gFLT, 0 none); then for fingers A, B, C and the scissor the echo of the
# requested position, the position and the current.
uint8 gACT
uint8 gMOD
uint8 gGTO
uint8 gIMC
uint8 gSTA
uint8 gDTA
uint8 gDTB
uint8 gDTC
uint8 gDTS
uint8 gFLT
uint8 gPRA
uint8 gPOA
uint8 gCUA
uint8 gPRB
uint8 gPOB
uint8 gCUB
uint8 gPRC
uint8 gPOC
uint8 gCUC
uint8 gPRS
uint8 gPOS
uint8 gCUS
