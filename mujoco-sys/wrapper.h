#include <mujoco/mujoco.h>
#include <GL/osmesa.h>
#include <GL/gl.h>
