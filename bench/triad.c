/* Single-core memory bandwidth, STREAM triad a[i] = b[i] + 3 c[i] over three 320 MB arrays,
 * best of 5: the bound docs/PERFORMANCE.md compares element kernels with.
 * gcc -O2 -o triad bench/triad.c && ./triad */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
int main(){ size_t n=40000000; double *a=malloc(n*8),*b=malloc(n*8),*c=malloc(n*8);
 for(size_t i=0;i<n;i++){a[i]=0;b[i]=1;c[i]=2;}
 double best=1e9; for(int r=0;r<5;r++){ struct timespec t0,t1; clock_gettime(CLOCK_MONOTONIC,&t0);
 for(size_t i=0;i<n;i++) a[i]=b[i]+3.0*c[i];
 clock_gettime(CLOCK_MONOTONIC,&t1); double s=(t1.tv_sec-t0.tv_sec)+1e-9*(t1.tv_nsec-t0.tv_nsec); if(s<best)best=s;}
 printf("triad %.1f GB/s (24 B per element counted; %.1f with write-allocate)\n", 24.0*n/best/1e9, 32.0*n/best/1e9); return a[7]>0?0:1;}
