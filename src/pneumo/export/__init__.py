"""Code generation: a controller as C, IEC 61131-3 Structured Text and an Arduino sketch,
its solenoid stage, and the software- and processor-in-the-loop checks."""
